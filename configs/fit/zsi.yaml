# The ZSI baseline: conventional forward model (Fig. 2a) with the policy and consistency loss.
model: zsi
loss: regression
