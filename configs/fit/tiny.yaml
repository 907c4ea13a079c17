# A fit of a few seconds on CPU, for the tests (tests/conftest.py, test_fit.py, ...): a small
# model, short windows, two epochs and a reach stage of a few dozen steps. The quickstart does
# not use it: scripts/quickstart sets its own smaller-than-default values with --set.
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
