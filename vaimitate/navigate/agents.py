"""Agents behind one interface: given the goal view, pick an action per view or stop.

Every learned agent stops by the same rule: the unit-normalised feature distance between the
current view and the goal view falls under the checkpoint's calibrated threshold. The random
agent uses a checkpoint's stop rule too when one is given (otherwise it never stops, and so never
succeeds: success requires stopping at the goal).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
import torch

from vaimitate.config import NOOP
from vaimitate.learn.system import VARSystem
from vaimitate.sim.planner import Region, shortest_path
from vaimitate.sim.world import World

STOP = -1
"""what ``act`` returns to end the trial at the current pose"""


class Agent(Protocol):
    """Views are the (42, 42) uint8 model views, except for an agent whose ``reads_rgb`` is
    True (the nav stack on ``reach.encoder=rgb``): it gets the camera's (H, W, 3) RGB frames.
    The attribute is optional; the trial loop (trials.py) reads it with a False default."""

    name: str

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        """A new trial toward ``goal``, the goal view."""

    def act(self, obs: np.ndarray) -> int:
        """obs: the current view -> an action 0..3 or STOP."""


AFTER_BUMP = ("keep", "forget-prev", "reset")
"""what a policy agent does after its move was blocked (its bumper, not a pose): keep its
state, forget its previous action (the policy never saw a blocked move in training, and a
copying policy would push on), or also start a fresh LSTM state"""


def _tensor(view: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(view))[None, None]  # (1, 1, 42, 42)


class Stopper:
    """The shared stop rule of a checkpoint: distance(φ(obs), φ(goal)) < threshold."""

    def __init__(self, system: VARSystem):
        self.system, self.phi_goal = system, None

    def reset(self, goal: np.ndarray) -> None:
        self.phi_goal = self.system.encode(_tensor(goal))

    def __call__(self, phi: torch.Tensor) -> bool:
        return bool(self.system.at_goal(phi, self.phi_goal)[0])


class RandomAgent:
    """Uniformly random actions (the paper's Random baseline)."""

    def __init__(self, stopper: Stopper | None = None):
        self.name, self.stopper, self.rng = "Random", stopper, np.random.default_rng(0)

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        self.rng = rng
        if self.stopper:
            self.stopper.reset(goal)

    def act(self, obs: np.ndarray) -> int:
        if self.stopper and self.stopper(self.stopper.system.encode(_tensor(obs))):
            return STOP
        return int(self.rng.integers(0, 4))


class LearnedAgent:
    """The policy of a checkpoint (ZSI, ours), or the inverse model's greedy action (Inverse).

    The LSTM state and the previous action are carried across the whole trial, as in training
    they are carried across the window.
    """

    def __init__(
        self,
        system: VARSystem,
        name: str,
        greedy: bool = False,
        lstm_reset: int = 0,
        after_bump: str = "keep",
    ):
        """lstm_reset: start a fresh LSTM state every this many steps (0 = never; training
        windows are ``window`` steps from a zero state); after_bump: one of AFTER_BUMP."""
        if after_bump not in AFTER_BUMP:
            raise ValueError(f"unknown after_bump '{after_bump}' (valid: {', '.join(AFTER_BUMP)})")
        if lstm_reset < 0:
            raise ValueError(f"lstm_reset must be 0 (never) or a number of steps, got {lstm_reset}")
        self.system, self.name = system, name
        self.lstm_reset, self.after_bump, self.steps = lstm_reset, after_bump, 0
        # the Inverse baseline is greedy by definition; a policy samples unless told otherwise
        self.greedy = greedy or system.policy is None
        self.stopper = Stopper(system)
        self.generator = torch.Generator().manual_seed(0)
        self.state, self.prev = None, torch.tensor([-1])

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        self.stopper.reset(goal)
        self.generator.manual_seed(int(rng.integers(2**31)))
        self.state, self.prev, self.steps = None, torch.tensor([-1]), 0

    def bumped(self) -> None:
        """The last move was blocked (called by the trial loop)."""
        if self.after_bump in ("forget-prev", "reset"):
            self.prev = torch.tensor([-1])
        if self.after_bump == "reset":
            self.state = None

    def act(self, obs: np.ndarray) -> int:
        phi = self.system.encode(_tensor(obs))
        if self.stopper(phi):
            return STOP
        if self.system.policy is None:  # Inverse: best movement action of g(φ, φ_goal)
            logits, _ = self.system.policy_step(phi, self.stopper.phi_goal, self.prev)
            logits[:, NOOP] = -torch.inf  # a no-op toward a goal out of view would be a stall
            action = logits.argmax(-1)
        else:
            if self.lstm_reset and self.steps and self.steps % self.lstm_reset == 0:
                self.state = None
            action, self.state = self.system.act(
                phi,
                self.stopper.phi_goal,
                self.prev,
                self.state,
                greedy=self.greedy,
                generator=self.generator,
            )
        self.prev = action
        self.steps += 1
        return int(action[0])


class OracleAgent:
    """Privileged: plans the shortest path from its true pose and stops at its end (tests). It
    reads ground truth by design, so the trial loop does not seal it (vaimitate/truth.py)."""

    privileged = True

    def __init__(self, world: World, region: Region, max_steps: int = 200):
        self.name, self.world, self.region, self.max_steps = "Oracle", world, region, max_steps
        self.plan: list[int] = []

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        self.plan = (
            shortest_path(self.world, self.world.pose, self.region, max_steps=self.max_steps) or []
        )

    def act(self, obs: np.ndarray) -> int:
        return self.plan.pop(0) if self.plan else STOP


class StopAtOnce:
    """Stops before moving: must always fail (unless spawned inside the goal region)."""

    name = "Stop"

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        pass

    def act(self, obs: np.ndarray) -> int:
        return STOP


def method_name(system: VARSystem) -> str:
    """The paper's row label of a checkpoint: Inverse, ZSI, Ours-C-N, Ours-G-T, ..."""
    cfg = system.cfg
    if cfg.model == "inverse":
        return "Inverse"
    if cfg.model == "zsi":
        return "ZSI"
    return f"Ours-{cfg.fusion[0].upper()}-{cfg.loss[0].upper()}"


AGENTS: dict[str, Callable[..., Agent]] = {
    "random": RandomAgent,
    "inverse": LearnedAgent,
    "zsi": LearnedAgent,
    "ours": LearnedAgent,
}
"""agent name -> class; inverse, zsi and ours need a checkpoint of that model"""
