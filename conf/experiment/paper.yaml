# @package _global_
# The paper's whole grid (section 5): python run.py -m +experiment=paper
# The sweep is the product program x controller x lookahead x seed; `grid` keeps the paper's cells,
# `seeds` the seeds of each controller, and the others are skipped at once.  OPT and RBC do not depend on K: they run once per program.
grid:
  opt: [3]
  rbc: [3]
  mpc: [3, 6, 12, 24, 36, 48]
  mpcc: [3, 6, 12, 24, 36, 48]
  mpccl: [3, 6, 12]
  dpc: [3, 6, 12, 24]
  rlc: [3, 6, 12, 24]
# Independent training runs per cell: the learners several (their spread is part of the result),
# the deterministic controllers one (their seed changes nothing).
seeds:
  dpc: 3
  mpccl: 3
  rlc: 2
hydra:
  sweeper:
    # Controller outermost: every program's OPT comes first, so the other jobs find their baseline
    # instead of computing it again in parallel.
    params:
      controller: opt,rbc,mpc,mpcc,mpccl,dpc,rlc
      program: tou,rtp,pc
      lookahead: 3,6,12,24,36,48
      seed: 0,1,2
