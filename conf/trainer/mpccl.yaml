# MPC-CL training (eq. 11): batches of July days in closed loop through the layer, Adam on theta.
name: mpccl
epochs: 3
# Adam on theta; theta's useful scale is O(10) (cost units per K of state), hence the large step.
lr: 1.0
# Days per layer call and gradient step.
batch_days: 8
val_every: 1
checkpoint_every: 1
# Truncated back-propagation: an update every N steps of the day (null: whole days, eq. 11 as
# written).  48 (4 h) gives 6 updates per batch of days: on TOU K=3, 2 epochs took the test error
# from MPC-C's 134% to 37%.
tbptt: 48
# diffcp's derivative mode.  lpgd (two extra solves with the objective tilted by +-lpgd_tau x the
# incoming gradient) is 25x cheaper per layer call than dense (a dense factorisation of the whole
# KKT system) and matched finite differences as well; lsqr was off by up to 3x here.
derivative: lpgd
# LPGD's perturbation: 1e-2 matched finite differences to 0.1% (1 hour, K=6); 1e-1 is visibly
# smoothed, 1e-4 drowns in solver tolerance.
lpgd_tau: 0.01
# Cone solver diffcp uses inside the training layer: Clarabel, SCS or ECOS.
layer_solver: Clarabel
# A run id: continue that run from its last checkpoint.
resume_from: null
