# OPT: full-day open-loop optimum of the exact nonconvex problem (CasADi + IPOPT).
defaults:
  - /trainer@_global_.trainer: none
_target_: lbcx.controllers.opt.OPT
name: opt
# IPOPT starts; the best converged one is kept.  The day problem is nonconvex, but the best of
# [min_power, cool, mid] is below min_power alone by hundredths of a percent at most, for three
# times the time.  Alone, min_power is the fastest start, and the closest on TOU and RTP.
starts: [min_power]
# Extra IPOPT options, e.g. {tol: 1e-6}.
ipopt: {}
progress: ${progress}
