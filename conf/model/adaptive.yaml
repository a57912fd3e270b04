# Adaptive: the controllers start from the published model; MPC and MPC-C re-identify it from the
# test days' own data (their sensors' readings) every `every` nights, on the last `window` days
# (null: all so far), and plan the next day on it.  Learners and RBC keep the published model; OPT
# stays on the true plant.  python run.py model=adaptive controller=mpc lookahead=48 +condition=mismatch_mid
_target_: lbcx.identify.protocol.Adaptive
name: adaptive
every: 1
window: null
method: output_error
progress: ${progress}
