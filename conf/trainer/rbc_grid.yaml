# Re-tune the RBC set-point schedule on the training days before testing:
#   python run.py controller=rbc trainer=rbc_grid
# The best schedule and the whole table are logged to the MLflow run (rbc_schedule.yaml,
# rbc_grid.csv).  `make rbc-search` prints it for all programs.
# Every setting, its type and default: lbcx.learning.trainers.RBCGridTrainer (override here or on the command line,
# e.g. trainer.epochs=20).
defaults:
  - rbc_grid_schema
  - _self_
