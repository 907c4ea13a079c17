"""The trials of an evaluation as independent units, and what plays them.

A run is a ``Plan`` (decided once, in the parent: the checked episodes, every trial's shortest
path, the agents' names) and its units, one per (agent, episode, trial) in the order of the
tables. A unit's result depends on nothing but the plan and its own (seed, episode, trial)
seed: agents start each trial afresh, so units can be played in any order, by any process, or
by parts on different machines (parallel.py, merge.py) and give the same records.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from itertools import product
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch

from vaimitate.config import EvalConfig
from vaimitate.learn.system import VARSystem
from vaimitate.navigate.agents import Agent, method_name
from vaimitate.navigate.diagnosis import GraphTruth, diagnose, graph_truths
from vaimitate.navigate.episodes import Episode
from vaimitate.navigate.plots import action_similarity, trial_video
from vaimitate.navigate.trials import run_trial, trial_dict
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import World

VIEW_EVERY = 5
"""every this many views of a trial feed the action-similarity figure (Fig. 12)"""


@contextmanager
def one_thread() -> Iterator[None]:
    """Torch on one thread while trials play. A batch of one view gains nothing from more (on a
    busy machine, spinning threads made an encoding 20-50 times slower), every worker process
    plays on one, and so any number of workers computes the same floats."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


class Unit(NamedTuple):
    """One trial of a run: ``index`` is its place in trials.json."""

    index: int
    agent: int
    episode: int
    trial: int


class Result(NamedTuple):
    index: int
    trial: dict
    """its trials.json record, diagnosis included"""
    similarity: list[list[list[float]] | None]
    """per checkpoint (None: an Inverse one, which draws none), the (4, 4) action similarity
    averaged over this trial's views (``plots.action_similarity``)"""
    views: int
    """how many views that average is over"""


@dataclass(frozen=True)
class Plan:
    """What every trial of a run shares, decided once before the first."""

    cfg: EvalConfig
    """after the episodes file's own checks"""
    env: dict[str, Any]
    """the test world's description (``sim.world.describe_env``)"""
    episodes: list[Episode]
    """checked (``path`` set)"""
    shortest: dict[tuple[int, int], int]
    """(episode, trial) -> actions of the shortest path from that trial's jittered start"""
    methods: list[str]
    """the agents' names, in the tables' order"""
    videos: int
    """trials per agent and episode to film"""

    def units(self) -> list[Unit]:
        """Every trial of the run, agent by agent, episode by episode."""
        grid = product(range(len(self.methods)), range(len(self.episodes)), range(self.cfg.trials))
        return [Unit(i, a, e, k) for i, (a, e, k) in enumerate(grid)]


def similarity_names(systems: list[VARSystem]) -> list[str | None]:
    """The checkpoints' names on the similarity figures (None: Inverse, no forward model)."""
    return [None if s.cfg.model == "inverse" else method_name(s) for s in systems]


class Runner:
    """Plays units in one world with one set of agents (built once, reused for every unit)."""

    def __init__(
        self,
        plan: Plan,
        world: World,
        agents: list[Agent],
        systems: list[VARSystem],
        truths: list[GraphTruth | None] | None = None,
    ):
        """truths: ``diagnosis.graph_truths(agents)`` if already at hand."""
        if [a.name for a in agents] != plan.methods:
            raise ValueError("the agents are not the plan's")
        self.plan, self.world, self.agents, self.systems = plan, world, agents, systems
        self.truths = graph_truths(agents) if truths is None else truths

    def run(self, unit: Unit, videos_to: Path) -> Result:
        """Play one unit; films it into ``videos_to`` if it is among the first ``videos``."""
        plan, agent = self.plan, self.agents[unit.agent]
        ep, e, k = plan.episodes[unit.episode], unit.episode, unit.trial
        frames: list[np.ndarray] = []
        t = run_trial(
            self.world, agent, ep, e, k, plan.cfg, frames, shortest=lambda s: plan.shortest[(e, k)]
        )
        trace = getattr(agent, "trace", None)
        t.diagnosis = diagnose(t, ep.goal, plan.cfg, trace, self.truths[unit.agent])
        if k < plan.videos:
            goal = self.world.camera.render(*ep.goal)
            trial_video(frames, goal, videos_to / f"video-{agent.name}-{ep.name}-{k}.gif")
        if not frames:  # max_steps=0
            return Result(unit.index, trial_dict(t), [None] * len(self.systems), 0)
        grey = to_model_view(np.stack(frames[::VIEW_EVERY]))  # (N, 42, 42)
        sims = [
            None if name is None else action_similarity(s, grey).astype(float).tolist()
            for s, name in zip(self.systems, similarity_names(self.systems), strict=True)
        ]
        return Result(unit.index, trial_dict(t), sims, len(grey))

    def run_all(
        self, units: list[Unit], videos_to: Path, on_result: Callable[[Result], Any]
    ) -> list[Result]:
        """Every unit here, in order."""
        out = []
        with one_thread():
            for u in units:
                out.append(self.run(u, videos_to))
                on_result(out[-1])
        return out
