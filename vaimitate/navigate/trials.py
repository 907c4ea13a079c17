"""Goal-finding trials and the paper's Table IV.

A trial spawns the robot near an episode's start (seeded jitter), shows the agent the goal view,
and steps until the agent stops or ``max_steps`` actions have passed. It succeeds when the agent
stops within ``success_m`` and ``success_deg`` of the goal pose. ``failures`` breaks each
method's trials down by cause (``CAUSES``; the evaluator's ``diagnosis.py`` assigns them).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import asdict, dataclass, field

import numpy as np

from vaimitate.config import EvalConfig
from vaimitate.navigate.agents import STOP, Agent
from vaimitate.navigate.episodes import Episode
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.robot import wrap
from vaimitate.sim.world import World
from vaimitate.truth import sealed

CAUSES = (
    "success",
    "goal mis-localised",
    "lost on the way",
    "wrong edge taken",
    "passed without stopping",
    "spun in place",
    "stopped early",
    "timed out",
)
"""every trial gets exactly one; goal mis-localised, lost and wrong edge need a graph agent's
trace (diagnosis.py)"""
SPIN_STEPS = 48
"""spun in place: this many consecutive actions without moving 1 cm (two full turns at 15°)"""


def longest_still(trajectory: list[list[float]]) -> int:
    """(T, 3) poses -> the longest run of consecutive actions after which the robot had not
    moved 1 cm (turns in place, blocked moves, no-ops)."""
    traj = np.asarray(trajectory, np.float64).reshape(-1, 3)
    best = run = 0
    for still in np.hypot(*np.diff(traj[:, :2], axis=0).T) < 0.01:
        run = run + 1 if still else 0
        best = max(best, run)
    return best


@dataclass
class Trial:
    method: str
    episode: str
    trial: int
    seed: list[int]
    success: bool
    stopped: bool
    steps: int
    """actions taken before stopping (or max_steps)"""
    shortest: int
    """actions of the shortest path from this trial's start into the goal region"""
    path_m: float
    final_m: float
    final_deg: float
    collisions: int
    reached: bool = False
    """the trajectory entered the goal region at some step, stopped there or not (it tells the
    policy's share of a failure from the stop rule's)"""
    trajectory: list[list[float]] = field(default_factory=list)
    """(steps + 1, 3) poses"""
    diagnosis: dict = field(default_factory=dict)
    """why it failed, from the simulator's truth (``diagnosis.diagnose``; {} until then)"""

    @property
    def outcome(self) -> str:
        """The cause the trajectory alone tells (any agent): success, passed without stopping
        (it was in the region but did not stop there), stopped early, or timed out."""
        if self.success:
            return "success"
        if self.reached:
            return "passed without stopping"
        if self.longest_spin >= SPIN_STEPS:
            return "spun in place"
        return "stopped early" if self.stopped else "timed out"

    @property
    def longest_spin(self) -> int:
        """See ``longest_still``."""
        return longest_still(self.trajectory)

    @property
    def spl(self) -> float:
        """Success weighted by (shortest / taken) path length, in actions (Anderson et al.)."""
        return float(self.success) * self.shortest / max(self.shortest, self.steps, 1)


def jittered_start(
    world: World, ep: Episode, cfg: EvalConfig, rng: np.random.Generator
) -> tuple[float, float, float]:
    """The episode's start moved by a small seeded jitter, kept collision-free."""
    x0, y0, yaw0 = ep.start
    for _ in range(100):
        x, y = x0 + rng.normal(0, cfg.jitter_m), y0 + rng.normal(0, cfg.jitter_m)
        yaw = yaw0 + math.radians(rng.uniform(-cfg.jitter_deg, cfg.jitter_deg))
        if world.is_free(x, y, yaw):
            return x, y, yaw
    return ep.start


def _model_view(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 -> (42, 42) the model view."""
    return to_model_view(rgb[None])[0]


def _fence(agent: Agent) -> Callable[[], AbstractContextManager]:
    """What the agent's calls run inside: sealed from ground truth (vaimitate/truth.py), unless
    the agent is a test's privileged oracle (``privileged = True``)."""
    if getattr(agent, "privileged", False):
        return nullcontext
    return lambda: sealed(agent.name)


def run_trial(
    world: World,
    agent: Agent,
    ep: Episode,
    index: int,
    k: int,
    cfg: EvalConfig,
    frames: list[np.ndarray] | None = None,
    shortest: Callable[[tuple[float, float, float]], int] | None = None,
) -> Trial:
    """One trial; appends the RGB views to ``frames`` if given (for videos)."""
    seed = [cfg.seed, index, k]
    rng = np.random.default_rng(seed)
    start = jittered_start(world, ep, cfg, rng)
    # an agent whose encoder reads the camera's RGB frames gets them (reach.encoder=rgb);
    # every other agent sees the 42x42 grey model view
    view = (lambda rgb: rgb) if getattr(agent, "reads_rgb", False) else _model_view
    goal_view = view(world.camera.render(*ep.goal))
    world.robot.set_pose(*start)
    fence = _fence(agent)
    with fence():
        agent.reset(goal_view, rng)
    traj = [list(world.pose)]
    region = ep.region(cfg)
    reached = region.contains(*world.pose)
    collisions, steps, stopped, path_m = 0, 0, False, 0.0
    for _ in range(cfg.max_steps):
        rgb = world.render()
        if frames is not None:
            frames.append(rgb)
        with fence():
            a = agent.act(view(rgb))
        if a == STOP:
            stopped = True
            break
        before = world.pose
        hit = bool(world.step(a))
        collisions += int(hit)
        if hit and hasattr(agent, "bumped"):
            with fence():
                agent.bumped()  # a bumper signal, as the explorer had; never a pose
        steps += 1
        path_m += math.hypot(world.pose[0] - before[0], world.pose[1] - before[1])
        traj.append(list(world.pose))
        reached = reached or region.contains(*world.pose)
    x, y, yaw = world.pose
    final_m = math.hypot(x - ep.goal[0], y - ep.goal[1])
    final_deg = abs(math.degrees(wrap(yaw - ep.goal[2])))
    success = stopped and final_m <= cfg.success_m and final_deg <= cfg.success_deg
    return Trial(
        method=agent.name,
        episode=ep.name,
        trial=k,
        seed=seed,
        success=success,
        stopped=stopped,
        steps=steps,
        shortest=shortest(start) if shortest else ep.path,
        path_m=round(path_m, 3),
        final_m=round(final_m, 3),
        final_deg=round(final_deg, 1),
        collisions=collisions,
        reached=reached,
        trajectory=[[round(v, 4) for v in p] for p in traj],
    )


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score 95% interval of a success rate k/n."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def cell(trials: list[Trial]) -> str:
    """The paper's cell: `k/n (mean steps of the successful ones)` or `Fail`."""
    wins = [t.steps for t in trials if t.success]
    if not wins:
        return "Fail"
    return f"{len(wins)}/{len(trials)} ({np.mean(wins):.1f})"


def table(trials: list[Trial], episodes: list[str]) -> tuple[str, list[dict]]:
    """Table IV as markdown, and its rows as dicts (one per method)."""
    methods = list(dict.fromkeys(t.method for t in trials))
    head = [
        "Method",
        *episodes,
        "Success (95% CI)",
        "SPL",
        "Final dist. (m)",
        "Collisions",
        "Stopped",
        "Reached goal",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    rows = []
    for m in methods:
        mine = [t for t in trials if t.method == m]
        k, n = sum(t.success for t in mine), len(mine)
        lo, hi = wilson(k, n)
        row = {
            "method": m,
            **{e: cell([t for t in mine if t.episode == e]) for e in episodes},
            "successes": k,
            "trials": n,
            "ci95": [round(lo, 3), round(hi, 3)],
            "spl": round(float(np.mean([t.spl for t in mine])), 3),
            "final_m": round(float(np.mean([t.final_m for t in mine])), 3),
            "collisions": round(float(np.mean([t.collisions for t in mine])), 2),
            "stopped": sum(t.stopped for t in mine),
            "reached": sum(t.reached for t in mine),
        }
        rows.append(row)
        lines.append(
            "| "
            + " | ".join(
                [
                    m,
                    *(row[e] for e in episodes),
                    f"{k}/{n} [{lo:.2f}, {hi:.2f}]",
                    f"{row['spl']:.3f}",
                    f"{row['final_m']:.2f}",
                    f"{row['collisions']:.1f}",
                    f"{row['stopped']}/{n}",
                    f"{row['reached']}/{n}",
                ]
            )
            + " |"
        )
    return "\n".join(lines), rows


def failures(trials: list[Trial]) -> tuple[str, list[dict]]:
    """The failure breakdown as markdown (one row per method, a column per cause, counts out
    of its trials) and its rows as dicts {"method", "trials", cause: count}."""
    methods = list(dict.fromkeys(t.method for t in trials))
    head = ["Method", *(c[0].upper() + c[1:] for c in CAUSES)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    rows = []
    for m in methods:
        mine = [t for t in trials if t.method == m]
        causes = [t.diagnosis.get("cause", t.outcome) for t in mine]
        row = {"method": m, "trials": len(mine), **{c: causes.count(c) for c in CAUSES}}
        rows.append(row)
        lines.append("| " + " | ".join([m, *(f"{row[c]}/{len(mine)}" for c in CAUSES)]) + " |")
    return "\n".join(lines), rows


def trial_dict(t: Trial) -> dict:
    return {**asdict(t), "spl": round(t.spl, 4)}
