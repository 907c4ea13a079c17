"""The ground-truth firewall: what no agent may read while it acts.

The simulator knows where the robot is, the room's layout knows where everything stands, and an
exploration dataset records every frame's pose. Agents may read none of it: the evaluator uses
it to score and explain trials, and nothing else does. ``sealed`` marks a stretch of code as an
agent's (the trial loop wraps every ``reset`` and ``act`` in it, and ``evaluate`` the agents'
construction); inside it, every guarded accessor (``guard``) raises ``GroundTruthError``:
``Robot.pose`` and so ``World.pose``, ``World.room``, ``Catalog.pose``.

A context variable, not a global: a worker process or thread starts unsealed, and a seal ends
with its ``with`` block even when the agent raises.
"""

from __future__ import annotations

import contextvars
from collections.abc import Iterator
from contextlib import contextmanager

_SEALED: contextvars.ContextVar[str | None] = contextvars.ContextVar("sealed", default=None)


class GroundTruthError(RuntimeError):
    """Agent code read ground truth (a pose or the room's layout) while it acted."""


@contextmanager
def sealed(who: str) -> Iterator[None]:
    """Inside: ``who`` (an agent's name) acts, and ground truth is out of reach."""
    token = _SEALED.set(who)
    try:
        yield
    finally:
        _SEALED.reset(token)


def guard(what: str) -> None:
    """Raise if an agent is acting: called by every accessor of ground truth."""
    who = _SEALED.get()
    if who is not None:
        raise GroundTruthError(f"agent {who} read {what} while it acted (ground truth is sealed)")


@contextmanager
def unsealed() -> Iterator[None]:
    """The evaluator's own reads inside an agent's stretch (none today): explicit, and rare."""
    token = _SEALED.set(None)
    try:
        yield
    finally:
        _SEALED.reset(token)
