# DPC training (eq. 13): Adam on the mean daily cost of shuffled batches of training days,
# rolled out through the exact torch plant.
# Every setting, its type and default: lbcx.learning.trainers.DPCTrainer (override here or on the command line,
# e.g. trainer.epochs=20).
defaults:
  - dpc_schema
  - _self_
