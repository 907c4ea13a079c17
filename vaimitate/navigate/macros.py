"""Recorded action runs made short: turns that cancel removed.

The explorer turns left and right at random between its moves, so the recorded actions between
two frames of a segment hold turns that undo each other. The robot's actions obey a small
algebra the agent knows without reading a pose: a no-op changes nothing, ``turn_right`` and
``turn_left`` undo each other, and ``FULL_TURN`` turns of one kind come back to the start.
``compress`` applies it: every run of turns between two forward moves becomes its net turn,
the shorter way round. Forward moves are kept as recorded (none is blocked in the data: a bump
ends a segment).
"""

from __future__ import annotations

import numpy as np

from vaimitate.config import NOOP

FORWARD, RIGHT, LEFT = 0, 1, 2


def net_turn(turns: int, full_turn: int) -> list[int]:
    """Net right turns (negative: left) -> the fewest turn actions with that effect."""
    turns %= full_turn
    if turns > full_turn // 2:
        turns -= full_turn
    return [RIGHT] * turns if turns > 0 else [LEFT] * (-turns)


def compress(actions: list[int] | np.ndarray, full_turn: int = 24) -> list[int]:
    """Recorded actions -> the shortest action list with the same effect under the algebra of
    the module docstring (``full_turn``: turns in a full circle, 360 / turn_step_deg)."""
    out: list[int] = []
    turns = 0
    for a in actions:
        a = int(a)
        if a == RIGHT:
            turns += 1
        elif a == LEFT:
            turns -= 1
        elif a == FORWARD:
            out += net_turn(turns, full_turn)
            out.append(FORWARD)
            turns = 0
        elif a != NOOP:
            raise ValueError(f"unknown action {a}")
    return out + net_turn(turns, full_turn)
