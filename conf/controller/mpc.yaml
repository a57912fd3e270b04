# MPC: receding horizon on the exact nonconvex model (paper section 3.2), CasADi.
# Plans over `lookahead` steps (or `horizon` if set); one parametric NLP per K, warm-started.
defaults:
  - /trainer@_global_.trainer: none
_target_: lbcx.controllers.mpc.MPC
name: mpc
horizon: null
# fatrop: structure-exploiting interior point (Riccati recursion over the stages), primal warm start,
# a failed solve retried with IPOPT; ipopt: IPOPT + MUMPS on the same NLP, primal-dual warm start.
# Measured (TOU, K=12 and 48, 4 August days): fatrop 0.42 and 1.27 s/day, ipopt 1.11 and 2.09, same costs.
solver: fatrop
# Extra options over lbcx.controllers.mpc.FATROP_OPTS (and FATROP_PC_OPTS for PC), e.g. {tol: 1e-5}.
fatrop: {}
warm_start: true
# FATROP's NLP functions (objective, constraints and their derivatives) compiled to C once and cached
# in data/compiled/ (lbcx/compiled.py); false: CasADi's virtual machine.  Same plans to the bit;
# PC, 3 August days, the two interleaved: K=12 0.91 -> 0.78 s/day, K=48 3.22 -> 2.71.  The first
# use of a K compiles (K=48: about 14 s); without a C compiler ($CC or cc) it warns and runs uncompiled.
compile: true
# Extra IPOPT options over lbcx.controllers.mpc.MPC_IPOPT, e.g. {tol: 1e-8}.
ipopt: {}
# Comfort and PC terms as smooth aux-variable squared distances (OPT's form) instead of max(., 0)^2:
# same problem.  IPOPT: 32% faster on PC at K=48, 10-27% slower on TOU and on PC at K=12;
# FATROP: 37% slower on PC at K=48 (13.8 iterations per solve against 11.1).
smooth: false
