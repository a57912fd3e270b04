# Controllers without offline training select this trainer.
# Every setting, its type and default: lbcx.learning.trainers.NoTrainer (override here or on the command line,
# e.g. trainer.epochs=20).
defaults:
  - none_schema
  - _self_
