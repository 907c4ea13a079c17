"""Homing labels for the policy (``policy_target=odometry``): the move toward the goal frame.

Behaviour cloning of a random walk labels every step with the explorer's action, which says
where the goal is only over the window's last few steps (README, the policy ablation: the
memoryless policy's accuracy falls to a goal-blind guess from 5 steps out). This module gives
a label that points at the goal at every step instead. Within a window, the robot's own
integrated actions (learn/odometry.py ``window_odometry``: no pose is read) put the goal frame
s_T at a known offset from every frame s_t. The label is the first move of "turn toward the
goal's position, drive to it, then turn to its heading", one action per 15° or 0.1 m:

- farther than half a forward step: turn toward the goal's bearing while it is more than half
  a turn off, else forward;
- closer: turn toward the goal's heading while it is more than half a turn off, else no-op.

At the window's last step (the goal is the next frame) this is the recorded action itself, so
the label agrees with behaviour cloning exactly where the goal is the inverse model's question
(tests/test_homing.py). It ignores obstacles: the line to the goal may cross furniture the
explorer went round. It is a positive control for the policy (can it steer from φ when its
labels carry the goal?), not the paper's method.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from vaimitate.config import NOOP
from vaimitate.learn.odometry import FORWARD, LEFT, RIGHT, window_odometry

POLICY_TARGETS = ("recorded", "odometry")
"""FitConfig.policy_target: the explorer's action (the paper) or the homing move of this module"""


def homing_actions(action: Tensor, step_m: float, turn_deg: float) -> Tensor:
    """action: (B, T) int64 recorded actions of windows inside one segment each -> (B, T)
    int64: at step t, the first move from frame t toward the window's last frame s_T."""
    odo = window_odometry(action, step_m, turn_deg).double()  # (B, T+1, 3)
    here, goal = odo[:, :-1], odo[:, -1:]
    dx, dy = goal[..., 0] - here[..., 0], goal[..., 1] - here[..., 1]
    yaw = here[..., 2]
    ahead = dx * yaw.cos() + dy * yaw.sin()
    left = -dx * yaw.sin() + dy * yaw.cos()
    far = torch.hypot(ahead, left) > step_m / 2
    bearing = torch.atan2(left, ahead)
    turn_to = torch.remainder(goal[..., 2] - yaw + math.pi, 2 * math.pi) - math.pi
    angle = torch.where(far, bearing, turn_to)
    # half a turn, less a hair so that a recorded turn's exact ±15° counts as a turn
    half = math.radians(turn_deg) / 2 - 1e-6
    settled = torch.where(far, torch.full_like(action, FORWARD), torch.full_like(action, NOOP))
    return torch.where(
        angle > half,
        torch.full_like(action, LEFT),
        torch.where(angle < -half, torch.full_like(action, RIGHT), settled),
    )
