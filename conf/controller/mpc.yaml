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
# Comfort and PC terms as smooth aux-variable squared distances (OPT's form) instead of max(., 0)^2:
# same optimum; measured 32% faster on PC at K=48, 10-27% slower on TOU and on PC at K=12.
smooth: false
