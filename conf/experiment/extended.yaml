# @package _global_
# The paper's grid plus the cells it could not train: MPC-CL at K = 24 and 48 (the paper called
# longer lookaheads "time and memory prohibitive"), beside MPC and MPC-C at the same K.
# python run.py -m +experiment=extended
defaults:
  - paper
  - _self_
grid:
  mpccl: [3, 6, 12, 24, 48]
