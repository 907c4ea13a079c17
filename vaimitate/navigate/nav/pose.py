"""The pose algebra of the nav agent: its dead reckoning, and moving a map fix by it.

Poses are (3,) [x, y, yaw] arrays (metres, radians, yaw counter-clockwise). The robot knows how
it moves (a forward step of ``step_m``, a turn of ``turn_deg``); nothing here reads where it is.
"""

from __future__ import annotations

import math

import numpy as np

from vaimitate.config import FORWARD, LEFT, RIGHT
from vaimitate.sim.robot import wrap

__all__ = ["carry", "circular_mean", "dead_reckon", "wrap"]


def dead_reckon(
    odo: np.ndarray, action: int, blocked: bool, step_m: float, turn_deg: float
) -> np.ndarray:
    """odo: (3,) the agent's pose in its own frame -> (3,) after ``action`` at its nominal
    size. A blocked move (the bumper says so) moved nothing, a turn included: against furniture
    the robot's footprint can block a turn; a no-op moves nothing either."""
    x, y, yaw = (float(v) for v in odo)
    if blocked:
        return np.array([x, y, yaw])
    if action == FORWARD:
        x, y = x + step_m * math.cos(yaw), y + step_m * math.sin(yaw)
    elif action in (LEFT, RIGHT):
        yaw += math.radians(turn_deg) * (1 if action == LEFT else -1)
    return np.array([x, y, yaw])


def carry(fix: np.ndarray, odo_then: np.ndarray, odo_now: np.ndarray) -> np.ndarray:
    """fix: (3,) the map pose matched at an earlier view; odo_then, odo_now: (3,) the dead
    reckoning then and now -> (3,) the map pose the moves since lead to from ``fix``: the
    relative motion, expressed in the frame of the view then, composed onto the fix."""
    dx, dy = odo_now[0] - odo_then[0], odo_now[1] - odo_then[1]
    c, s = math.cos(odo_then[2]), math.sin(odo_then[2])
    ahead, left = c * dx + s * dy, -s * dx + c * dy  # the move in the frame of the view then
    c, s = math.cos(fix[2]), math.sin(fix[2])
    turn = odo_now[2] - odo_then[2]
    return np.array([fix[0] + c * ahead - s * left, fix[1] + s * ahead + c * left, fix[2] + turn])


def circular_mean(yaw: np.ndarray) -> float:
    """(N,) headings in radians -> their circular mean (the angle of the mean unit vector)."""
    return math.atan2(np.sin(yaw).mean(), np.cos(yaw).mean())
