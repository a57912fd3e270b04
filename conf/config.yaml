# lbcx experiment: compose building, DR program, controller (which picks its trainer),
# lookahead and day selection.  `python run.py controller=opt program=pc lookahead=24`.
# Every key is checked against the schema in lbcx/config.py (typos are refused).
defaults:
  - lbcx_schema
  - building: small_office
  - data: greensboro
  - program: tou
  - controller: rbc
  - forecast: perfect
  - plant: nominal
  - model: exact
  # Multirun (-m) jobs run in parallel processes (conf/hydra/launcher/local.yaml: joblib,
  # hydra.launcher.n_jobs sets how many); hydra/launcher=ray runs them as tasks on a Ray cluster.
  - override hydra/launcher: local
  - _self_

# Forecast lookahead K in 5-minute steps (1..288).
lookahead: 12
seed: 0
# Learners train and validate on the forecast model they are tested with (false: on perfect forecasts).
forecast_in_training: true
# Set by +condition=... (conf/condition/, the robustness grid); logged as the tag `condition`.
condition: perfect
# Progress bars on day loops and solves.
progress: true
# Compute OPT (the baseline of test/rel_error_vs_opt) when the store has no matching OPT run.
baseline: true
# Processes the test days are spread over (independent closed loops; OPT and MPC gain, RBC does not).
workers: 1
# torch and BLAS threads of this job; null: the cores it was given (a multirun job: the machine's
# cores over hydra.launcher.n_jobs; a Ray task: its num_cpus; else the CPUs this process may use).
threads: null
# A run whose resolved config matches a FINISHED run in the store is skipped unless force=true;
# a FAILED or killed learner's run is re-run from its last checkpoint.
force: false
# Set by conf/experiment/*.yaml: {controller: [lookaheads]}, {controller: seeds} and
# {controller: {key: value}}.
grid: null
seeds: null
overrides_by_controller: null

# Three disjoint splits (README, "Training, validation and test days"): learners train on July
# less its last week, choose their checkpoint on that week, and every controller is scored once
# on August.  The price file starts on 2020-07-01, so the held-out week comes out of July.
days:
  train: {start: "2020-07-01", end: "2020-07-24", limit: null, dates: null}
  val: {start: "2020-07-25", end: "2020-07-31", limit: null, dates: null}
  test: {start: "2020-08-01", end: "2020-08-31", limit: null, dates: null}
  # A window of each day (tests use short days): first step and number of 5-minute steps.
  start_step: 0
  n_steps: 288

mlflow:
  tracking_uri: ${oc.env:MLFLOW_TRACKING_URI,sqlite:///runs/mlflow.db}
  experiment: lbcx-${program.name}

hydra:
  run:
    dir: runs/hydra/${now:%Y-%m-%d}/${now:%H-%M-%S}-${hydra.job.override_dirname}
  sweep:
    dir: runs/hydra/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}-${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [progress]
