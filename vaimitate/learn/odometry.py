"""Odometry: where the robot was, relative to where it started a segment, from its own actions.

The explorer records the action it took at every frame (forward ``forward_step_m``, a turn of
``turn_step_deg`` right or left, or a no-op), and a segment ends at a bump, so inside a segment
every action moved the robot by its nominal step. Integrating them gives each frame's pose in
its segment's own frame, and so the relative pose of any two frames of one segment, from
nothing but the actions: path integration, the agent's own knowledge of how it moved. No
recorded pose is read (tests/test_odometry.py checks the integration against them, as the
positive control: in the kinematic room they agree to 1e-6 m).

The stop threshold's ``stop_pairs=odometry`` labels validation pairs with it
(learn/threshold.py) and the nav stack's metric map starts from it; the reach stage's labels were
once built on it too (``reach.labels=odometry``, retired: the gap labels won).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import Tensor

from vaimitate.config import FORWARD, LEFT, RIGHT
from vaimitate.data.frames import Catalog


def segment_odometry(action: np.ndarray, segment: np.ndarray, step_m: float, turn_deg: float):
    """action, segment: (F,) int64 -> (F, 3) float64 [x, y, yaw] of every frame in the frame of
    its segment's first view (x ahead, y left, yaw counter-clockwise, radians, unwrapped).

    A move is "forward by step_m along the heading" or "turn by ±turn_deg" (world.py's moves);
    the last frame of a segment has no action (-1) and moves nothing."""
    turn = math.radians(turn_deg)
    d_yaw = np.where(action == LEFT, turn, np.where(action == RIGHT, -turn, 0.0))
    d_fwd = np.where(action == FORWARD, step_m, 0.0)
    first = np.r_[True, segment[1:] != segment[:-1]]
    starts = np.flatnonzero(first)
    # cumulative sums restarted at every segment: subtract each segment's sum before its start
    seg_id = np.cumsum(first) - 1

    def restart(inc: np.ndarray) -> np.ndarray:
        """(F,) the sum of ``inc`` over the frames before each frame in its segment."""
        before = np.r_[0.0, np.cumsum(inc)[:-1]]
        return before - before[starts][seg_id]

    yaw = restart(d_yaw)
    # a forward move at frame k goes along yaw[k] (it does not turn: turns are their own actions)
    x = restart(d_fwd * np.cos(yaw))
    y = restart(d_fwd * np.sin(yaw))
    return np.stack([x, y, yaw], axis=1)


def catalog_odometry(cat: Catalog) -> np.ndarray:
    """(F, 3) ``segment_odometry`` of a dataset, with the step sizes it was recorded with."""
    return segment_odometry(cat.action, cat.segment, *env_steps(cat.env))


def relative(pose: np.ndarray, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """pose: (F, 3) [x, y, yaw] (``segment_odometry``'s, for pairs of one segment, or recorded
    poses); pairs: (N, 2) frames -> (N,) distance in m and (N,) absolute heading difference in
    degrees (in [0, 180])."""
    a, b = pose[pairs[:, 0]], pose[pairs[:, 1]]
    m = np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1])
    deg = np.abs(np.degrees((a[:, 2] - b[:, 2] + np.pi) % (2 * np.pi) - np.pi))
    return m, deg


def window_odometry(action: Tensor, step_m: float, turn_deg: float) -> Tensor:
    """action: (B, T) int64, each window inside one segment -> (B, T+1, 3) [x, y, yaw] of its
    frames in the frame of its first (``segment_odometry`` per window, in torch)."""
    turn = math.radians(turn_deg)
    d_yaw = torch.where(action == LEFT, turn, torch.where(action == RIGHT, -turn, 0.0))
    d_fwd = torch.where(action == FORWARD, step_m, 0.0).double()
    zero = torch.zeros_like(d_fwd[:, :1])
    yaw = torch.cat([zero, d_yaw.double().cumsum(1)], 1)  # (B, T+1)
    x = torch.cat([zero, (d_fwd * yaw[:, :-1].cos()).cumsum(1)], 1)
    y = torch.cat([zero, (d_fwd * yaw[:, :-1].sin()).cumsum(1)], 1)
    return torch.stack([x, y, yaw], -1).float()


def env_steps(env: dict | None) -> tuple[float, float]:
    """(forward_step_m, turn_step_deg) of a dataset's env description (the defaults without)."""
    cfg = (env or {}).get("config", {})
    return float(cfg.get("forward_step_m", 0.10)), float(cfg.get("turn_step_deg", 15.0))
