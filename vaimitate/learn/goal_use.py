"""Metrics that can see whether the policy uses its goal, not only its previous action.

The explorer repeats an action 1–5 times, so copying a_{t−1} scores about 0.76 overall accuracy,
and perfect use of the goal in a window's last steps moves overall accuracy by about 0.01. Two
views separate copying from goal use:

- **switch steps** (a_t ≠ a_{t−1}, with a known a_{t−1}): copying scores exactly 0 there, so any
  accuracy above the best goal-blind guess among the three other actions is the goal's (and the
  view's) doing; reported as accuracy and NLL.
- **accuracy by horizon** h = steps from frame t to the goal (1 … H): at h = 1 the goal is the
  next frame and the policy can do what the inverse model does; far from the goal it cannot.

``GoalUse`` accumulates sums over a validation epoch and reduces them across DDP ranks, so the
figures are those of the whole validation set whatever the number of devices.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import Tensor


def step_stats(logits: Tensor, action: Tensor) -> tuple[Tensor, Tensor]:
    """logits: (N, 4), action: (N,) int64 -> (correct (N,) bool, nll (N,) float32)."""
    nll = F.cross_entropy(logits.float(), action, reduction="none")
    return logits.argmax(-1) == action, nll


def switch_mask(action: Tensor, prev_action: Tensor) -> Tensor:
    """action, prev_action: (...) int64 (prev −1 = none) -> (...) bool: a_t ≠ a_{t−1}, known."""
    return (prev_action >= 0) & (action != prev_action)


def window_horizons(batch_size: int, steps: int, device: torch.device) -> Tensor:
    """(B, T) int64 steps to the goal when the goal is the window's last frame: T, T−1, …, 1."""
    h = torch.arange(steps, 0, -1, device=device)
    return h[None].expand(batch_size, -1)


def horizon_weights(batch_size: int, steps: int, power: float, device: torch.device) -> Tensor:
    """(B, T) float32 weights h^(−power) of the window's steps, h = T … 1 steps to its last
    frame, scaled to mean 1 so the action term keeps its size. power 0: all ones (the paper).

    Of a window's T steps only the last few carry the goal: a random walk's action h steps out
    is as random as the explorer, and the policy trained on all T equally reaches 0.72 at h = 1
    against 0.92 trained on the last step alone (scripts/probes/policy.py --last-only)."""
    w = window_horizons(batch_size, steps, device).float().pow(-power)
    return w / w[0].mean()


class GoalUse:
    """Sums for switch-step accuracy/NLL and accuracy by horizon over one validation epoch."""

    def __init__(self, max_horizon: int) -> None:
        self.max_horizon = max_horizon
        self.reset()

    def reset(self) -> None:
        # [switch correct, switch count, switch nll sum]; per horizon 1..H: correct, count
        self.switch = torch.zeros(3, dtype=torch.float64)
        self.by_h = torch.zeros(2, self.max_horizon, dtype=torch.float64)

    def update(self, logits: Tensor, action: Tensor, prev: Tensor, horizon: Tensor) -> None:
        """logits: (N, 4), action, prev, horizon: (N,) int64 (horizon 1..H; larger are dropped)."""
        correct, nll = step_stats(logits.detach(), action)
        correct, nll = correct.double().cpu(), nll.double().cpu()
        sw = switch_mask(action, prev).cpu()
        self.switch += torch.stack([correct[sw].sum(), sw.sum().double(), nll[sw].sum()])
        h = horizon.cpu()
        keep = (h >= 1) & (h <= self.max_horizon)
        idx = h[keep] - 1
        self.by_h[0].index_add_(0, idx, correct[keep])
        self.by_h[1].index_add_(0, idx, torch.ones_like(correct[keep]))

    def compute(self, reduce_sum: Callable[[Tensor], Tensor] | None = None) -> dict[str, object]:
        """The epoch's figures; ``reduce_sum`` sums a tensor over DDP ranks (None: one process)."""
        switch, by_h = self.switch, self.by_h
        if reduce_sum is not None:
            switch, by_h = reduce_sum(switch), reduce_sum(by_h)
        n = float(switch[1])
        acc = [round(float(c / m), 4) if m > 0 else None for c, m in zip(*by_h, strict=True)]
        return {
            "policy_acc_switch": float(switch[0]) / n if n else float("nan"),
            "policy_nll_switch": float(switch[2]) / n if n else float("nan"),
            "switch_steps": int(n),
            "policy_acc_by_horizon": acc,
        }
