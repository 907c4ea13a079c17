# The paper's settings (docs/design.md, "The objective"): Ours-C-N. Values here override the FitConfig defaults.
model: ours
fusion: concat
loss: ntuple
batch_size: 16
window: 20
lr: 1.0e-3  # the paper says 1e-4: see FitConfig.lr for why we do not
beta: 0.1
eta: 0.1
