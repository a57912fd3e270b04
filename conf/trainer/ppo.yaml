# PPO for RLC (RLlib).  Training stops at the first budget reached (null: no limit from that one).
# Every setting, its type and default: lbcx.learning.trainers.PPOTrainer (override here or on the command line,
# e.g. trainer.epochs=20).
defaults:
  - ppo_schema
  - _self_
