# A few seconds on CPU: smoke tests and the quick-start on a small dataset.
dim: 64
batch_size: 4
window: 12
max_epochs: 2
val_fraction: 0.2
log_every: 1
reach:
  steps: 30
  batch_size: 64
  hidden: 32
  encoder_steps: 20
  encoder_batch: 16
