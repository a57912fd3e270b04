# Re-tune the RBC set-point schedule on the training days before testing:
#   python run.py controller=rbc trainer=rbc_grid
# The grid (lbcx.controllers.rbc.RBCGrid); the best schedule and the whole table are logged
# to the MLflow run (rbc_schedule.yaml, rbc_grid.csv).  `make rbc-search` prints it for all programs.
name: rbc_grid
grid:
  precool_start: ["06:00", "08:00", "09:00", "10:00", "11:00"]
  precool_sp: [20.5, 21.5, 22.5, 23.5]
  occupied_sp: [23.0, 23.5, 24.0]
  p_flow: [0.25, 0.5, 1.0]
  p_temp: [0.5, 1.0]
  night_sp: 27.5
  occupied: ["07:00", "18:00"]
