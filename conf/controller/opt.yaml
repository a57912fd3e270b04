# OPT: full-day open-loop optimum of the exact nonconvex problem (CasADi + IPOPT).
defaults:
  - /trainer@_global_.trainer: none
_target_: lbcx.controllers.opt.OPT
name: opt
# IPOPT starts; the best converged one is kept.  The day problem is nonconvex, but on 24 test
# days (8 per program) the best of [min_power, cool, mid] was at most 0.04% (mean 0.004%) below
# min_power alone, for 3x the time.
starts: [min_power]
# Extra IPOPT options, e.g. {tol: 1e-6}.
ipopt: {}
progress: ${progress}
