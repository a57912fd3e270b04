# DPC for a building whose model may be wrong (docs/decisions.md, "The spread of DPC's drawn buildings"):
# each training day on its own building drawn around the model with the mismatch_high level's spreads,
# from initial zone temperatures off by N(0, 1 K^2), for 300 epochs.
# python run.py controller=dpc trainer=dpc_robust
defaults:
  - dpc_schema
  - _self_
epochs: 300
randomize_dynamics: 0.1
randomize_gains: 0.2
randomize_T0_k: 1.0
