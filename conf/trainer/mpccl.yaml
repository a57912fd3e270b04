# MPC-CL training (eq. 11): batches of training days in closed loop through the layer, Adam on theta.
# Every setting, its type and default: lbcx.learning.trainers.MPCCLTrainer (override here or on the command line,
# e.g. trainer.epochs=20).
defaults:
  - mpccl_schema
  - _self_
