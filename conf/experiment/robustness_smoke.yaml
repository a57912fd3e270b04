# @package _global_
# The robustness grid's code paths on two short days, one seed, in a few minutes:
# python run.py -m +experiment=robustness_smoke
defaults:
  - smoke
  - _self_
grid:
  opt: [3]
  rbc: [3]
  mpc: [6]
  mpcc: [6]
  mpccl: [3]
  dpc: [3]
  rlc: [3]
seeds: {}
hydra:
  sweeper:
    params:
      +condition: perfect,noise_mid,persistence,mismatch_mid,miami
      controller: opt,rbc,mpc,mpcc,mpccl,dpc,rlc
      program: tou,pc
      lookahead: 3,6
      seed: 0
