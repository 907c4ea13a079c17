"""The batch that the DataModule yields and the LightningModule consumes."""

from __future__ import annotations

from typing import NamedTuple

import torch


class Window(NamedTuple):
    """A batch of B goal-relabelled windows of T transitions, all inside one segment each.

    obs: (B, T+1, 1, 42, 42) uint8   greyscale frames s_0 .. s_T
    action: (B, T) int64             a_t, the action taken at frame t (0..3, paper order)
    prev_action: (B, T) int64        a_{t-1}; -1 where there is none (the segment's first frame)
    goal: (B, 1, 42, 42) uint8       the goal view (default: s_T, the window's last frame)
    pose: (B, T+1, 3) float32        x, y, yaw of each frame (for analysis, not for learning)
    cont: (B,) bool or None          window b continues window b of the batch before in its
                                     segment (policy_state=carry, data/lanes.py): the policy's
                                     LSTM state carries over; False (or None) starts from zeros
    """

    obs: torch.Tensor
    action: torch.Tensor
    prev_action: torch.Tensor
    goal: torch.Tensor
    pose: torch.Tensor
    cont: torch.Tensor | None = None
