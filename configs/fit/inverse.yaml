# The Inverse baseline (Nair et al.): encoder + inverse model only.
model: inverse
