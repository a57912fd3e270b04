# OPT: full-day open-loop optimum of the exact nonconvex problem (CasADi + IPOPT).
defaults:
  - /trainer@_global_.trainer: none
_target_: lbcx.controllers.opt.OPT
name: opt
# IPOPT starts; the best converged one is kept.  The day problem is nonconvex: on all 93 test
# days (31 per program, Dec 16) the best of [min_power, cool, mid] was below min_power alone by
# at most 0.016% (TOU), 0.041% (RTP), 0.052% (PC), mean 0.002-0.006%, for 3x the time.  Each
# start wins on some days (min_power on 44 of 93).  Alone, min_power is the closest on TOU and
# RTP and the fastest everywhere; on PC `mid` is closer (at most 0.015%) but 1.8x slower.
starts: [min_power]
# Extra IPOPT options, e.g. {tol: 1e-6}.
ipopt: {}
progress: ${progress}
