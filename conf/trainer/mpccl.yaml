# MPC-CL training (eq. 11): batches of July days in closed loop through the layer, Adam on theta.
name: mpccl
# 9 epochs: at K=12 on TOU the validation cost flattens after epoch 8 (868; OPT 830, MPC K=48
# 891), reached at about 1,070 s here (2 cores); a 10th epoch adds 150 s for nothing.
epochs: 9
# Adam on theta; theta's useful scale is O(10) (cost units per K of state).  1.0 random-walked
# theta (test cost rose over 4 epochs at K=12); 0.3 learned steadily (measured Dec 2026).
lr: 0.3
# Days per layer call and gradient step.
batch_days: 8
# Validation (the August days, no gradient) every 2 epochs and at the last: ~20 s each at K=12.
val_every: 2
checkpoint_every: 1
# Truncated back-propagation: an update every N steps of the day (null: whole days, eq. 11 as
# written), the cuts at a random offset per batch.  96 (8 h) spans the pre-cooling before the
# 12:00-18:00 peak and what it saves in the peak: TOU K=12, 4 epochs at lr 0.3: test cost 951
# (MPC-C K=12: 1,052).  12 and 48 (1 and 4 h) cut that link: the cost did not improve.
tbptt: 96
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
