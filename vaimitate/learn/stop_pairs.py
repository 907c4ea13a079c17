"""The stop threshold's validation pairs, collected batch by batch and cut once an epoch.

``StopPairs`` keeps, for one validation epoch, the near and far pair distances of every batch
(labelled by ``cfg.stop_pairs``, learn/threshold.py) and at the epoch's end gathers them from
every DDP rank and applies ``cfg.stop_rule``. The system (learn/system.py) writes the cut into
its ``stop_threshold`` buffer.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import Tensor

from vaimitate.config import FitConfig
from vaimitate.learn.threshold import STOP_RULES, Calibration, gather_1d, labelled_pairs


class StopPairs:
    """Near and far unit distances of one validation epoch (each a list of (n,) tensors)."""

    def __init__(self, cfg: FitConfig, env: dict[str, Any] | None) -> None:
        self.cfg, self.env = cfg, env
        self.near: list[Tensor] = []
        self.far: list[Tensor] = []

    def reset(self) -> None:
        self.near, self.far = [], []

    def add(self, phi: Tensor, pose: Tensor, action: Tensor) -> None:
        """phi: (B, T+1, D), pose: (B, T+1, 3), action: (B, T) of one validation batch."""
        cfg = self.cfg
        near, far = labelled_pairs(
            cfg.stop_pairs, phi.detach(), pose, action, self.env, cfg.stop_m, cfg.stop_deg
        )
        self.near.append(near)
        self.far.append(far)

    def cut(
        self,
        all_gather: Callable[[Tensor], Tensor],
        world: int,
        device: torch.device | str,
    ) -> tuple[Calibration | None, str]:
        """The epoch's threshold by ``cfg.stop_rule`` over every rank's pairs (None when there
        are no near or no far pairs), and a line saying how many there were. Empties the lists."""
        near = gather_1d(self.near, all_gather, world, device)
        far = gather_1d(self.far, all_gather, world, device)
        self.reset()
        found = STOP_RULES[self.cfg.stop_rule](near.cpu(), far.cpu(), self.cfg.stop_far_rate)
        counts = f"{near.numel()} near, {far.numel()} far by {self.cfg.stop_pairs}"
        return found, counts
