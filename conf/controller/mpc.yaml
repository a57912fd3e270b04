# MPC: receding horizon on the exact nonconvex model (paper section 3.2), CasADi.
# Plans over `lookahead` steps (or `horizon` if set); one parametric NLP per K, warm-started.
defaults:
  - /trainer@_global_.trainer: none
_target_: lbcx.controllers.mpc.MPC
name: mpc
horizon: null
# fatrop: structure-exploiting interior point (Riccati recursion over the stages), primal warm start,
# a failed solve retried with IPOPT; ipopt: IPOPT + MUMPS on the same NLP, primal-dual warm start.
# Same costs; fatrop takes less time per day.
solver: fatrop
# Extra options over lbcx.solvers.nlp.FATROP_OPTS (and FATROP_PC_OPTS for PC), e.g. {tol: 1e-5}.
fatrop: {}
warm_start: true
# FATROP's NLP functions (objective, constraints and their derivatives) compiled to C once and cached
# in data/compiled/ (lbcx/solvers/compiled.py); false: CasADi's virtual machine.  Same plans to the
# bit, less time per day.  The first use of a K compiles (K=48: about 14 s); without a C compiler
# ($CC or cc) it warns and runs uncompiled.
compile: true
# Extra IPOPT options over lbcx.solvers.nlp.MPC_IPOPT, e.g. {tol: 1e-8}.
ipopt: {}
# Comfort and PC terms as smooth aux-variable squared distances (OPT's form) instead of max(., 0)^2:
# same problem.  Off: FATROP solves the kinked form faster, and IPOPT does on most programs and K.
smooth: false
