# MPC-CL training (eq. 11): batches of July days in closed loop through the layer, Adam on theta.
name: mpccl
epochs: 3
lr: 0.05
# Days per layer call and gradient step (all 31 July days: one step per epoch).
batch_days: 31
val_every: 1
checkpoint_every: 1
# Truncated back-propagation: an update every N steps of the day (null: whole days, eq. 11).
tbptt: null
# Cone solver diffcp uses inside the training layer: Clarabel, SCS or ECOS.
layer_solver: Clarabel
# A run id: continue that run from its last checkpoint.
resume_from: null
