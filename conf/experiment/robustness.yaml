# @package _global_
# Beyond the paper (its "future work"): the controllers under forecast error, plant mismatch and a
# climate shift.  python run.py -m +experiment=robustness
# Each condition (conf/condition/) is one setting; OPT is the regret baseline of each (clairvoyant
# of the true inputs and of the true building, on the test site).
grid:
  opt: [3]
  rbc: [3]
  mpc: [48]
  mpcc: [48]
  mpccl: [12]
  dpc: [3]
  rlc: [3]
seeds:
  dpc: 3
  mpccl: 3
  rlc: 2
hydra:
  sweeper:
    params:
      +condition: perfect,noise_low,noise_mid,noise_high,persistence,mismatch_low,mismatch_mid,mismatch_high,miami
      controller: opt,rbc,mpc,mpcc,mpccl,dpc,rlc
      program: tou,pc
      lookahead: 3,12,48
      seed: 0,1,2
