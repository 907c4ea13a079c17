"""`vaimitate evaluate`: every method on the same trials, Table IV, JSON and pictures.

All methods run on identical trials: trial k of episode e starts from the same jittered pose
(seed (seed, e, k)) whatever the method, so differences between rows are differences between
methods, not between spawn draws.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from vaimitate.config import ConfigError, EvalConfig, to_dict
from vaimitate.learn.checkpoint import FitError, load_system
from vaimitate.learn.system import VARSystem
from vaimitate.navigate.agents import Agent, LearnedAgent, RandomAgent, Stopper, method_name
from vaimitate.navigate.diagnosis import diagnose, graph_truths
from vaimitate.navigate.episodes import (
    Episode,
    EpisodeError,
    check_episode,
    file_checks,
    load_episodes,
)
from vaimitate.navigate.plots import (
    action_similarity,
    similarity_figure,
    trajectory_maps,
    trial_video,
)
from vaimitate.navigate.report import staged
from vaimitate.navigate.trials import (
    Trial,
    failures,
    jittered_start,
    run_trial,
    table,
    trial_dict,
)
from vaimitate.sim.camera import to_model_view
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


def evaluate(
    agents: list[Agent],
    systems: list[VARSystem],
    cfg: EvalConfig,
    out: Path,
    progress: TrialProgress | None = None,
    videos: int = 1,
) -> dict[str, Any]:
    """Run every agent on every trial; write table.md (Table IV and the failure breakdown),
    trials.json (each trial with its ``diagnosis``), summary.json, figures: all at the end, so
    an interrupted run leaves nothing that looks complete (report.py)."""
    room, raw = load_episodes(cfg.episodes)
    cfg = file_checks(cfg)  # e.g. near.yaml: 5-15 actions, goal may be in view
    env = with_motion(check_environment(systems, room), cfg.motion)
    start_time = time.perf_counter()
    with staged(out) as stage:
        summary = _run(agents, systems, cfg, env, raw, stage, progress, videos)
        summary["seconds"] = round(time.perf_counter() - start_time, 1)
        (stage / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary


def _run(
    agents: list[Agent],
    systems: list[VARSystem],
    cfg: EvalConfig,
    env: dict[str, Any],
    raw: list[Episode],
    out: Path,
    progress: TrialProgress | None,
    videos: int,
) -> dict[str, Any]:
    truths = graph_truths(agents)  # recorded poses of graph agents' memories: the report's only
    with world_from_description(env) as world:
        episodes = [check_episode(world, ep, cfg) for ep in raw]
        shortest = _shortest_paths(world, episodes, cfg)
        if progress:
            progress.begin(
                [(a.name, ep.name) for a in agents for ep in episodes for _ in range(cfg.trials)]
            )
        trials: list[Trial] = []
        views: list[np.ndarray] = []
        for agent, truth in zip(agents, truths, strict=True):
            for e, ep in enumerate(episodes):
                for k in range(cfg.trials):
                    frames: list[np.ndarray] = []
                    t = run_trial(
                        world,
                        agent,
                        ep,
                        e,
                        k,
                        cfg,
                        frames,
                        shortest=lambda s, e=e, k=k: shortest[(e, k)],
                    )
                    t.diagnosis = diagnose(t, ep.goal, cfg, getattr(agent, "trace", None), truth)
                    trials.append(t)
                    views.extend(frames[::5])
                    if k < videos:
                        goal = world.camera.render(*ep.goal)
                        trial_video(frames, goal, out / f"video-{agent.name}-{ep.name}-{k}.gif")
                    if progress:
                        progress.done(trial_dict(t))
        names = [ep.name for ep in episodes]
        md, rows = table(trials, names)
        fail_md, fail_rows = failures(trials)
        md += "\n\nFailures by cause (`diagnosis.py`), out of each method's trials:\n\n"
        md += fail_md
        for row, agent, truth, causes in zip(rows, agents, truths, fail_rows, strict=True):
            stopper = getattr(agent, "stopper", None)  # one row per agent, in order
            row["stop_threshold"] = (
                round(float(stopper.system.stop_threshold), 4) if stopper else None
            )
            row["closures"] = len(truth.pairs) if truth is not None else None
            row["closure_precision"] = truth.precision if truth is not None else None
            row["causes"] = {c: n for c, n in causes.items() if c not in ("method", "trials")}
        figures = [p.name for p in trajectory_maps(env, episodes, trials, out)]
    grey = to_model_view(np.stack(views)) if views else None
    for s in systems:
        if grey is not None and s.cfg.model != "inverse":
            sim = action_similarity(s, grey)
            name = f"similarity-{method_name(s)}.png"
            similarity_figure(sim, f"{method_name(s)}: action similarity", out / name)
            figures.append(name)
    summary = {
        "config": to_dict(cfg),
        "episodes": [vars(ep) for ep in episodes],
        "rows": rows,
        "figures": figures,
    }
    (out / "table.md").write_text(md + "\n")
    (out / "trials.json").write_text(json.dumps([trial_dict(t) for t in trials]))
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
