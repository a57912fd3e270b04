# OPT: full-day open-loop optimum of the exact nonconvex problem (CasADi + IPOPT).
defaults:
  - /trainer@_global_.trainer: none
_target_: lbcx.controllers.opt.OPT
name: opt
# Best of several IPOPT starts (the day problem is nonconvex).
starts: [min_power, cool, mid]
# Extra IPOPT options, e.g. {tol: 1e-6}.
ipopt: {}
progress: ${progress}
