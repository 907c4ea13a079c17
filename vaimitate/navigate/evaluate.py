"""`vaimitate evaluate`: every method on the same trials, Table IV, JSON and pictures.

All methods run on identical trials: trial k of episode e starts from the same jittered pose
(seed (seed, e, k)) whatever the method, so differences between rows are differences between
methods, not between spawn draws, and a trial's record never depends on which other agents,
trials or processes ran beside it. Each trial is a unit (runner.py) played in this process or
by workers (parallel.py), by the whole run or by parts merged later (merge.py); the outputs
are the same bytes every way (report.py).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from vaimitate.config import ConfigError, EvalConfig
from vaimitate.learn.checkpoint import FitError, load_system
from vaimitate.learn.system import VARSystem
from vaimitate.navigate.agents import Agent, LearnedAgent, RandomAgent, Stopper, method_name
from vaimitate.navigate.diagnosis import graph_truths
from vaimitate.navigate.episodes import (
    Episode,
    EpisodeError,
    check_episode,
    file_checks,
    load_episodes,
)
from vaimitate.navigate.merge import part_units, write_part
from vaimitate.navigate.parallel import run_parallel
from vaimitate.navigate.report import run_record, staged, write_report
from vaimitate.navigate.runner import Plan, Result, Runner
from vaimitate.navigate.trials import jittered_start
from vaimitate.sim.planner import shortest_path
from vaimitate.sim.robot import MOTIONS
from vaimitate.sim.world import World, describe_env, world_from_description

AGENT_NAMES = ("random", "inverse", "zsi", "ours", "nav")


class TrialProgress(Protocol):
    """What ``evaluate`` reports as it goes (the CLI's bar, or its lines in a log)."""

    def begin(self, trials: list[tuple[str, str]]) -> None:
        """(method, episode) of every trial the run will play, before the first."""

    def done(self, trial: dict) -> None:
        """A trial has finished: its trials.json record."""


def latest_checkpoint(runs: Path = Path("runs")) -> Path:
    """The last.ckpt of the newest run folder, or a FitError if there is none."""
    found = sorted(Path(runs).glob("*/checkpoints/last.ckpt"), key=lambda p: p.stat().st_mtime)
    if not found:
        raise FitError(
            f"no checkpoint found under {runs}/ (run `vaimitate fit` or pass --checkpoint)"
        )
    return found[-1]


def override_threshold(systems: list[VARSystem], value: object) -> None:
    """Every checkpoint stops at ``value`` instead of its calibrated threshold (sweeps)."""
    try:  # YAML reads 1e-6 (no dot) as a string
        threshold = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        threshold = math.nan
    if not 0 < threshold <= 2:
        raise ConfigError(f"stop_threshold must be a unit distance in (0, 2], got {value!r}")
    for s in systems:
        s.stop_threshold.fill_(threshold)


def build_agents(
    agents: list[str], checkpoints: list[Path], cfg: EvalConfig
) -> tuple[list[Agent], list[VARSystem]]:
    """One agent per checkpoint (its model decides the kind) plus the random baseline."""
    for a in agents:
        if a not in AGENT_NAMES:
            raise ValueError(f"unknown agent '{a}' (valid: {', '.join(AGENT_NAMES)})")
    check_motion(cfg.motion)  # before the checkpoints load and the graphs build
    systems = [load_system(p) for p in checkpoints]
    if cfg.stop_threshold is not None:
        override_threshold(systems, cfg.stop_threshold)
    if "nav" in agents and not systems:
        raise FitError("agent 'nav' needs a checkpoint (its features and fit data)")
    for a in agents:
        if a not in ("random", "nav") and not any(s.cfg.model == a for s in systems):
            raise FitError(
                f"agent '{a}' needs a checkpoint of a `--model {a}` fit "
                f"(got {', '.join(s.cfg.model for s in systems) or 'none'})"
            )
    out: list[Agent] = []
    if "random" in agents:
        # the random walker borrows the first checkpoint's stop rule (a fair, learned stop)
        out.append(RandomAgent(Stopper(systems[0]) if systems else None))
    for s in systems:
        if agents and s.cfg.model not in agents:
            continue
        greedy = cfg.policy == "greedy"
        out.append(LearnedAgent(s, method_name(s), greedy, cfg.lstm_reset, cfg.after_bump))
    if "nav" in agents:
        from vaimitate.navigate.nav.build import check_nav_config, make_nav_agent

        check_nav_config(cfg.nav)
        for s, path in zip(systems, checkpoints, strict=True):
            out.append(make_nav_agent(s, path, cfg.nav))
    names = [a.name for a in out]
    for i, a in enumerate(out):  # two checkpoints of one variant: tell the rows apart
        if names.count(a.name) > 1:
            a.name = f"{a.name}#{names[: i + 1].count(a.name)}"
    return out, systems


def check_motion(motion: str) -> None:
    """A one-line error for a test motion the robot does not have."""
    if motion and motion not in MOTIONS:
        raise ConfigError(f"unknown motion '{motion}' (valid: '', {', '.join(MOTIONS)})")


def with_motion(env: dict[str, Any], motion: str) -> dict[str, Any]:
    """The checkpoints' environment with the test's ``motion`` ("" keeps theirs): only the
    body's dynamics change, so every frame at a given pose is the same."""
    check_motion(motion)
    if not motion:
        return env
    return {**env, "config": {**env["config"], "motion": motion}}


def check_environment(systems: list[VARSystem], room: str) -> dict[str, Any]:
    """The environment all checkpoints were trained in; it must be the episodes' room."""
    envs = {json.dumps(s.env, sort_keys=True) for s in systems if s.env}
    if len(envs) > 1:
        raise EpisodeError("the checkpoints were trained in different environments")
    if not envs:
        from vaimitate.config import EnvConfig

        return describe_env(EnvConfig(room=room))
    env = json.loads(envs.pop())
    if env["config"]["room"] != room:
        raise EpisodeError(
            f"the episodes are for room '{room}' but the checkpoint was trained "
            f"in room '{env['config']['room']}'"
        )
    return env


@dataclass(frozen=True)
class Lineup:
    """The agents a run asks for, as the CLI names them: every worker process builds its own
    from this (it pickles; agents do not)."""

    agents: list[str]
    checkpoints: list[Path]
    cfg: EvalConfig

    def build(self) -> tuple[list[Agent], list[VARSystem]]:
        return build_agents(self.agents, self.checkpoints, self.cfg)


def evaluate(
    agents: list[Agent],
    systems: list[VARSystem],
    cfg: EvalConfig,
    out: Path,
    progress: TrialProgress | None = None,
    videos: int = 1,
    workers: int = 1,
    lineup: Lineup | None = None,
    part: tuple[int, int] | None = None,
) -> dict[str, Any] | None:
    """Run every agent on every trial; write table.md (Table IV and the failure breakdown),
    trials.json (each trial with its ``diagnosis``), summary.json, figures and timing.json, all
    at the end (report.py); returns the summary.

    ``workers`` > 1 plays the trials in that many processes, each building the ``lineup`` (the
    same bytes as one process). ``part`` (K, N) plays the K-th of N slices of the trials and
    writes part.json instead, for ``merge.merge``; it returns None.
    """
    if workers > 1 and lineup is None:
        raise ValueError("evaluate: workers > 1 needs the lineup each worker builds")
    room, raw = load_episodes(cfg.episodes)
    cfg = file_checks(cfg)  # e.g. near.yaml: 5-15 actions, goal may be in view
    env = with_motion(check_environment(systems, room), cfg.motion)
    start = time.perf_counter()
    truths = graph_truths(agents)  # recorded poses of graph agents' memories: the report's only
    with world_from_description(env) as world:
        episodes = [check_episode(world, ep, cfg) for ep in raw]
        shortest = _shortest_paths(world, episodes, cfg)
        plan = Plan(cfg, env, episodes, shortest, [a.name for a in agents], videos)
        checkpoints, requested = (lineup.checkpoints, lineup.agents) if lineup else ([], [])
        record = run_record(plan, agents, systems, truths, checkpoints, requested)
        units = plan.units() if part is None else part_units(plan.units(), part)
        if progress:
            progress.begin([(plan.methods[u.agent], episodes[u.episode].name) for u in units])

        def on_result(result: Result) -> None:
            if progress:
                progress.done(result.trial)

        with staged(out) as stage:
            if workers > 1 and len(units) > 1 and lineup is not None:
                results = run_parallel(plan, lineup.build, units, stage, workers, on_result)
            else:
                runner = Runner(plan, world, agents, systems, truths)
                results = runner.run_all(units, stage, on_result)
            timing = {
                "seconds": round(time.perf_counter() - start, 1),
                "workers": min(workers, len(units)),
                "trials": len(units),
            }
            if part is not None:
                write_part(stage, record, part, results, timing)
                return None
            summary = write_report(stage, record, results)
            (stage / "timing.json").write_text(json.dumps(timing, indent=1))
    return summary


def _shortest_paths(
    world: World, episodes: list[Episode], cfg: EvalConfig
) -> dict[tuple[int, int], int]:
    """Shortest path (actions) from each trial's jittered start: shared by all methods."""
    out = {}
    for e, ep in enumerate(episodes):
        for k in range(cfg.trials):
            start = jittered_start(world, ep, cfg, np.random.default_rng([cfg.seed, e, k]))
            path = shortest_path(world, start, ep.region(cfg), max_steps=cfg.max_path + 20)
            out[(e, k)] = len(path) if path is not None else ep.path
    return out
