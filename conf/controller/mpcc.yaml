# MPC-C: receding horizon on the convex twin (paper section 3.3), cvxpy.
# Linearised around the last applied action and the current temperatures; the plant stays exact.
defaults:
  - /trainer@_global_.trainer: none
_target_: lbcx.controllers.mpcc.MPCC
name: mpcc
horizon: null
# Any cvxpy conic solver that takes second-order cones: CLARABEL (default, fastest here), SCS, ECOS.
solver: CLARABEL
solver_options: {}
