# RBC: rule-based pre-cooling (paper section 3.6).  Schedules per program from
# `make rbc-search` (grid search on the July training days); set points in C.
defaults:
  - /trainer@_global_.trainer: none
_target_: lbcx.controllers.rbc.RBC
name: rbc
program: ${program.name}
band_width: 0.5
# trainer=rbc_grid re-tunes the schedule on the training days (see conf/trainer/rbc_grid.yaml).
trainer: ${trainer}
progress: ${progress}
schedules:
  # The best of make rbc-search's 330 schedules per program (lowest mean cost on the training days).
  tou: {setpoints: [["00:00", 27.5], ["06:00", 20.5], ["12:00", 24.0], ["18:00", 27.5]], p_flow: 0.5, p_temp: 1.0}
  rtp: {setpoints: [["00:00", 27.5], ["06:00", 23.5], ["12:00", 24.0], ["18:00", 27.5]], p_flow: 0.25, p_temp: 1.0}
  pc: {setpoints: [["00:00", 27.5], ["06:00", 21.5], ["12:30", 24.0], ["18:00", 27.5]], p_flow: 0.25, p_temp: 1.0}
