# Ours-G-T: gated fusion with the triplet ranking loss (eq. 5).
fusion: gated
loss: triplet
