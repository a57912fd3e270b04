# The default multirun launcher: joblib's parallel processes on this machine.
# (hydra/launcher=ray runs the same jobs as Ray tasks; n_jobs is joblib's key, so it is set here.)
defaults:
  - joblib
  - _self_

n_jobs: 2
