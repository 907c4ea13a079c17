"""What one training step gives (``StepOutput``) and the metrics the system keeps per stage."""

from __future__ import annotations

from typing import NamedTuple

from torch import Tensor, nn
from torchmetrics import MeanMetric
from torchmetrics.classification import MulticlassAccuracy

from vaimitate.models import N_ACTIONS, LSTMState

PROG_BAR = {"loss", "forward", "inverse", "action", "inverse_acc", "policy_acc"}
"""the logged names the progress bar shows"""


class StepOutput(NamedTuple):
    """What one batch gives; N = B*T transitions."""

    loss: Tensor
    terms: dict[str, Tensor]
    """unweighted named terms: forward, forward_regression, ..., inverse, consistency, action,
    next_goal (with next_goal_weight > 0)"""
    phi: Tensor
    """(B, T+1, D) φ of every frame"""
    action: Tensor
    """(N,) the recorded actions"""
    inverse_logits: Tensor
    """(N, 4)"""
    policy_logits: Tensor | None
    """(N, 4), None for the Inverse baseline"""
    forward_dist: Tensor | None
    """(N, 4) ‖f(s_t, e_i) − φ(s_{t+1})‖² for each action i, None for the Inverse baseline"""
    policy_state: LSTMState | None = None
    """the policy's LSTM state after the window's last step (policy_state=carry keeps it)"""


def stage_metrics(has_policy: bool) -> nn.ModuleDict:
    """The metrics of one stage (train or val): inverse accuracy and φ's norm, and with a
    policy its accuracy and the forward model's top-1."""
    found = {
        "inverse_acc": MulticlassAccuracy(N_ACTIONS, average="micro"),
        "feature_norm": MeanMetric(),
    }
    if has_policy:
        found["policy_acc"] = MulticlassAccuracy(N_ACTIONS, average="micro")
        # How often f(s_t, a_t) is the nearest of the four predictions to φ(s_{t+1}).
        found["forward_top1"] = MulticlassAccuracy(N_ACTIONS, average="micro")
    return nn.ModuleDict(found)
