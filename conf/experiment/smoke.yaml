# @package _global_
# Every code path of the paper grid on two short days, in minutes: python run.py -m +experiment=smoke
days:
  train: {limit: 2}
  val: {limit: 1}
  test: {limit: 2}
  start_step: 120
  n_steps: 24
grid:
  opt: [3]
  rbc: [3]
  mpc: [3, 6]
  mpcc: [3, 6]
  mpccl: [3]
  dpc: [3]
  rlc: [3]
# Two seeds of DPC: the seed axis, and a deterministic controller's second seed skipped.
seeds:
  dpc: 2
overrides_by_controller:
  # Two epochs of a few steps: compiling the rollout would take longer than training it eagerly.
  dpc: {trainer: {epochs: 2, compile_steps: 0}, controller: {hidden: [16]}}
  mpccl: {trainer: {epochs: 1}}
  rlc: {trainer: {iterations: 1, train_batch_size: 96, minibatch_size: 48, num_epochs: 1}, controller: {hidden: [16]}}
hydra:
  sweeper:
    # Controller outermost: every program's OPT comes first, so the other jobs find their baseline
    # instead of computing it again in parallel.
    params:
      controller: opt,rbc,mpc,mpcc,mpccl,dpc,rlc
      program: tou,rtp,pc
      lookahead: 3,6
      seed: 0,1
