# MPC-CL training (eq. 11): batches of July days in closed loop through the layer, Adam on theta.
name: mpccl
# 9 epochs: at K=12 on TOU the validation cost flattens after epoch 8; more epochs add time only.
epochs: 9
# Adam on theta; theta's useful scale is O(10) (cost units per K of state).  0.3 learns steadily;
# 1.0 makes theta random-walk.
lr: 0.3
# Days per layer call and gradient step.
batch_days: 8
# Validation (the August days, no gradient) every 2 epochs and at the last.
val_every: 2
checkpoint_every: 1
# Truncated back-propagation: an update every N steps of the day (null: whole days, eq. 11 as
# written), the cuts at a random offset per batch.  96 (8 h) spans the pre-cooling before the
# 12:00-18:00 peak and what it saves in the peak; shorter chunks cut that link and do not learn.
tbptt: 96
# diffcp's derivative mode.  lpgd (two extra solves with the objective tilted by +-lpgd_tau x the
# incoming gradient) is far cheaper per layer call than dense (a dense factorisation of the whole
# KKT system) and agrees with finite differences as well; lsqr is inaccurate on this problem.
derivative: lpgd
# LPGD's perturbation: 1e-2 agrees with finite differences; 1e-1 smooths the gradient visibly,
# 1e-4 drowns in solver tolerance.
lpgd_tau: 0.01
# Cone solver diffcp uses inside the training layer: Clarabel, SCS or ECOS.
layer_solver: Clarabel
# A run id: continue that run from its last checkpoint.
resume_from: null
