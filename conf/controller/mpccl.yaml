# MPC-CL: MPC-C plus a learned terminal cost theta_j . x_{t+K} per time window (paper section 3.4),
# trained through a cvxpylayers layer and the exact torch plant (eq. 11).
defaults:
  - /trainer@_global_.trainer: mpccl
_target_: lbcx.controllers.mpccl.MPCCL
name: mpccl
horizon: null
lookahead: ${lookahead}
# Windows of the day for theta_j (by the time of the horizon's end), and the terminal form:
# linear (the paper's) or quadratic (adds sum(q_j x^2), q_j >= 0).
windows: 24
form: linear
# Test-time solver (plain cvxpy problem); training uses trainer.layer_solver.
solver: CLARABEL
solver_options: {}
trainer: ${trainer}
# A run id: evaluate that run's best checkpoint, no training.
checkpoint: null
seed: ${seed}
progress: ${progress}
