"""The loss terms of eqs. 3, 5, 6/7, 8 and 10 as pure functions (no modules, no state).

Shapes: N is any number of samples (the system passes B*T transitions), D the feature size.
Every function returns a scalar: the mean over N of a per-sample loss. The weights that join the
terms (β, η, γ_T, γ_N, action_weight) live in ``vaimitate.learn.system``.

Distances are ‖a − b‖² divided by D (a per-feature mean), not summed over D as the first design
said. Summed, L_FR at initialisation is ~1500 for D = 256 against L_I ≈ 1.2, so even β = 0.1 lets
the forward term shrink φ towards a constant and the inverse model never leaves the class prior
(measured: 0.35 inverse accuracy after 1,500 steps for ours and ZSI). Per-feature, Ours-C-N
reaches 0.9 training inverse accuracy by step 200, and β keeps the meaning of a share of the
loss whatever D is.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor


def squared_distance(a: Tensor, b: Tensor) -> Tensor:
    """a, b: (..., D) -> (...): ‖a − b‖² / D, the mean squared difference per feature."""
    return (a - b).pow(2).mean(dim=-1)


def regression(pred: Tensor, target: Tensor) -> Tensor:
    """L_FR (eq. 3). pred φ̄(s_{t+1}), target φ(s_{t+1}): (N, D) -> mean of ‖pred − target‖²."""
    return squared_distance(pred, target).mean()


def triplet(pred: Tensor, target: Tensor, negative: Tensor, margin: float) -> Tensor:
    """L_FT (eq. 5) with squared L2 distances.

    pred φ̄(s_{t+1}), target φ(s_{t+1}), negative φ̄(s̃ⁱ_{t+1}) (one other action): (N, D)
    -> mean over N of max(0, m + ‖pred − target‖² − ‖pred − negative‖²).
    """
    hinge = margin + squared_distance(pred, target) - squared_distance(pred, negative)
    return hinge.clamp(min=0).mean()


def ntuple(pred: Tensor, target: Tensor, negatives: Tensor) -> Tensor:
    """L_FN (eq. 6), computed as the cross-entropy of eq. 7.

    pred: (N, D), target: (N, D), negatives: (N, K, D) with K = N_actions − 1 = 3
    -> mean over N of log(1 + Σ_i exp(predᵀneg_i − predᵀtarget)).

    Written as cross-entropy over the logits [predᵀtarget, predᵀneg_1, ..] with class 0, which
    uses logsumexp and stays finite when the dot products are large (the naive form overflows).
    """
    positive = (pred * target).sum(dim=-1, keepdim=True)  # (N, 1)
    negative = torch.einsum("nd,nkd->nk", pred, negatives)  # (N, K)
    logits = torch.cat([positive, negative], dim=1)  # (N, 1 + K)
    zeros = torch.zeros(pred.shape[0], dtype=torch.long, device=pred.device)
    # At least float32: under bf16 autocast the dot products would round badly.
    logits = logits.to(torch.promote_types(logits.dtype, torch.float32))
    return F.cross_entropy(logits, zeros)


def inverse_ce(logits: Tensor, action: Tensor) -> Tensor:
    """L_I (eq. 8). logits: (N, 4) from the inverse model, action: (N,) int64 -> mean CE."""
    return F.cross_entropy(logits, action)


def action_ce(logits: Tensor, action: Tensor, weight: Tensor | None = None) -> Tensor:
    """Policy behaviour cloning. logits: (N, 4) from the policy, action: (N,) int64 -> mean CE;
    with weight (N,) >= 0 the weighted mean Σ w·CE / Σ w (the horizon weighting)."""
    if weight is None:
        return F.cross_entropy(logits, action)
    ce = F.cross_entropy(logits, action, reduction="none")
    return (weight * ce).sum() / weight.sum()


DISTANCE_UNITS = {"mean": False, "sum": True}
"""per feature (‖·‖²/D) or summed over D (the paper's eqs.): True where the sum is meant"""


def consistency(pred: Tensor, target: Tensor, units: str = "mean") -> Tensor:
    """L_C (eq. 10). pred f(s_t, softmax π): (N, D), target φ(s_{t+1}): (N, D) -> mean over N.

    units "mean" divides ‖·‖² by D like every distance here; "sum" is the paper's ‖·‖² summed
    over D. Per feature, η·L_C's gradient on the policy is a fraction of a percent of the action
    cross-entropy's, so the view-action features barely shape the policy; summed, D times more.
    """
    d = squared_distance(pred, target)
    if DISTANCE_UNITS[units]:
        d = d * pred.shape[-1]
    return d.mean()
