"""The reach stage's losses, pure functions of tensors (learn/reach_fit.py sums them).

- ``gap_bin_loss``: the reachability head's (and the pixel encoder's) weighted cross-entropy
  over gap bins (models/reach.py ``gap_bins``); the weight is ``reach.far_weight`` for pairs of
  one segment far apart, 1 otherwise (learn/reach.py ``reach_pairs``).
- ``controller_loss``: the local controller's cross-entropy on the first movement action.
"""

from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor


def gap_bin_loss(logits: Tensor, bins: Tensor, weight: Tensor) -> Tensor:
    """logits: (B, 4) float, bins: (B,) int64 0..3, weight: (B,) float -> () the weighted mean
    cross-entropy, sum(w_b * CE_b) / sum(w_b)."""
    ce = F.cross_entropy(logits.float(), bins, reduction="none")  # (B,)
    return (ce * weight).sum() / weight.sum()


def controller_loss(logits: Tensor, action: Tensor) -> Tensor:
    """logits: (M, 4) float, action: (M,) int64 the first movement action -> () mean
    cross-entropy."""
    return F.cross_entropy(logits.float(), action)
