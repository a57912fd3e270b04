# DPC: a policy network trained through the exact differentiable plant (paper section 3.5).
defaults:
  - /trainer@_global_.trainer: dpc
_target_: lbcx.controllers.dpc.DPC
name: dpc
program: ${program.name}
lookahead: ${lookahead}
# Hidden layer sizes per program (paper: [512, 512] for TOU and RTP, [32, 32] for PC);
# `hidden` overrides them for every program.
hidden_by_program: {tou: [512, 512], rtp: [512, 512], pc: [32, 32]}
hidden: null
trainer: ${trainer}
# A run id: evaluate that run's best checkpoint, no training.
checkpoint: null
# Initial policy output: mid (middle of the box) or min_power.
init: mid
seed: ${seed}
device: cpu
progress: ${progress}
