building:
  params:
    u_min:
    - 0.22
    - 0.22
    - 0.22
    - 0.22
    - 0.32
    - 10.0
    u_max:
    - 2.2
    - 2.2
    - 2.2
    - 2.2
    - 3.2
    - 16.0
    comfort_penalty: 10.0
    T_init:
    - 26.0
    - 26.0
    - 26.0
    - 26.0
    - 26.0
  gains:
    tmy_file: 723170TYA.CSV
    year: 2020
    facade_azimuth:
    - 180.0
    - 90.0
    - 0.0
    - 270.0
    facade_length_m:
    - 27.69
    - 18.46
    - 27.69
    - 18.46
    wall_height_m: 3.05
    window_to_wall: 0.212
    shgc: 0.39
    albedo: 0.2
    zone_area_m2:
    - 113.45
    - 67.3
    - 113.45
    - 67.3
    - 149.66
    people_per_m2: 0.0538
    sensible_w_per_person: 72.0
    lighting_w_per_m2: 10.76
    plug_w_per_m2: 10.76
    occupancy_schedule:
    - 0
    - 0
    - 0
    - 0
    - 0
    - 0
    - 0.1
    - 0.2
    - 0.95
    - 0.95
    - 0.95
    - 0.95
    - 0.5
    - 0.95
    - 0.95
    - 0.95
    - 0.95
    - 0.3
    - 0.1
    - 0.1
    - 0.1
    - 0.1
    - 0.05
    - 0.05
    lighting_schedule:
    - 0.05
    - 0.05
    - 0.05
    - 0.05
    - 0.05
    - 0.1
    - 0.1
    - 0.3
    - 0.9
    - 0.9
    - 0.9
    - 0.9
    - 0.9
    - 0.9
    - 0.9
    - 0.9
    - 0.9
    - 0.5
    - 0.3
    - 0.3
    - 0.2
    - 0.2
    - 0.1
    - 0.05
    plug_schedule:
    - 0.4
    - 0.4
    - 0.4
    - 0.4
    - 0.4
    - 0.4
    - 0.4
    - 0.4
    - 0.9
    - 0.9
    - 0.9
    - 0.9
    - 0.8
    - 0.9
    - 0.9
    - 0.9
    - 0.9
    - 0.5
    - 0.4
    - 0.4
    - 0.4
    - 0.4
    - 0.4
    - 0.4
    gain_scale: 1.0
program:
  _target_: lbcx.programs.TOU
  name: tou
  peak_price: 10.0
  offpeak_price: 1.0
  peak_start: '12:00'
  peak_end: '18:00'
controller:
  _target_: lbcx.controllers.opt.OPT
  name: opt
  starts:
  - min_power
  - cool
  - mid
  ipopt: {}
  progress: true
lookahead: 12
seed: 0
progress: true
baseline: true
days:
  train:
    start: '2020-07-01'
    end: '2020-07-31'
    limit: null
    dates: null
  test:
    start: '2020-08-01'
    end: '2020-08-31'
    limit: 3
    dates: null
  start_step: 0
  n_steps: 288
data:
  dir: /work/shared/data/nrel-lbc
  exogenous_csv: null
mlflow:
  tracking_uri: sqlite:////tmp/mlt/mlflow.db
  experiment: lbcx-tou
