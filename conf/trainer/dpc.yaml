# DPC training (eq. 13): Adam on the mean daily cost of shuffled batches of July days,
# rolled out through the exact torch plant.
name: dpc
epochs: 100
lr: 1.0e-3
# constant, or cosine (decays to 0 over the epochs)
lr_schedule: constant
# Days per gradient step (31 July days: 4 steps per epoch at 8).
batch_days: 8
# Validation on the test days every N epochs (the best checkpoint by validation cost is tested).
val_every: 5
checkpoint_every: 5
grad_clip: 10.0
# float32 trains faster; float64 matches the numpy simulator to round-off.
dtype: float32
# A run id: continue that run from its last checkpoint.
resume_from: null
