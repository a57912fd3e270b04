# MPC: receding horizon on the exact nonconvex model (paper section 3.2), CasADi + IPOPT.
# Plans over `lookahead` steps (or `horizon` if set); one parametric NLP per K, warm-started.
defaults:
  - /trainer@_global_.trainer: none
_target_: lbcx.controllers.mpc.MPC
name: mpc
horizon: null
warm_start: true
# Extra IPOPT options over lbcx.controllers.mpc.MPC_IPOPT, e.g. {tol: 1e-8}.
ipopt: {}
