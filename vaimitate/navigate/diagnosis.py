"""Why a trial failed, from the simulator's truth: for the report only; no agent reads a pose.

Agents expose what they did and the evaluator explains it. A graph agent (the `nav` agent)
keeps ``trace``, one ``TraceEntry`` (navigate/nav/agent.py: its declared schema) per ``act``
call, in graph indices, and its ``memory`` keeps ``pairs`` (the loop closures) and ``source``
(the dataset folder). ``graph_truths`` loads that dataset's recorded poses (``catalog.pose``)
once per folder.

``diagnose`` gives every trial a dict; any agent gets ``cause``, ``reached_without_stopping``,
``entered_at`` (first trajectory index in the success region, or None), ``closest_m`` and
``false_stop_m`` / ``false_stop_deg`` (a stop outside the region; None otherwise). A graph agent
also gets ``goal_nodes`` ([{"node", "m", "deg"}]: the goal's matched frames against the goal
pose), ``goal_localised``, ``nodes`` (believed node per view), ``node_error`` ([m, deg] or None
per view: that node's recorded pose against the true pose), ``node_error_mean_m``,
``lost_share`` (share of views with a node over ``LOST_M`` off), ``goal_p`` ([P(same place),
P(reachable)] of each view and the goal, as the agent scored them, or None), ``to_goal`` (the
believed node's path cost to the goal per view, or None), ``view_to_goal`` (the cheapest of the
view's same-place frames', or None), ``wrong_edges``
([{"step", "from", "to", "m", "deg"}]: wrong closures it followed), ``stop_view`` (the view the
agent stopped or began homing at, or None) and ``stop_by`` (``stop``: the stop rule; ``arrive``:
the metric map, ``nav.stop.arrive_m``; or None).

A loop closure is wrong when its two frames were recorded more than ``CLOSURE_M`` or
``CLOSURE_DEG`` apart; a graph's closure precision is 1 - the share of wrong ones.

Causes, the first rule that holds (earliest in the causal chain first):

1. success: the trial succeeded.
2. goal mis-localised: no goal node was recorded within the success region of the goal pose
   (``success_m``, ``success_deg``): every plan led elsewhere from the first view on.
3. wrong edge taken: a plan crossed a wrong closure more than ``LOST_M`` apart and the agent
   followed it: before its next plan it believed it was at a node beyond the closure. It comes
   before "lost" because such a closure puts the believed node far off by itself. A followed
   closure 0.5-1 m apart is listed in ``wrong_edges`` but is no cause: on dev most of them
   were, and those trials failed by spinning in place with the node 0.2 m off.
4. lost on the way: the believed node was more than ``LOST_M`` from the true position at more
   than ``LOST_SHARE`` of the views where it had one (position only: the views of a turn in
   place share a position, and one heading off by 90° is no sign of being lost).
5. passed without stopping: it was in the success region at some step but did not stop there.
6. spun in place: ``SPIN_STEPS`` consecutive actions without moving (trials.py).
7. stopped early: it stopped outside the region, never having been in it.
8. timed out: everything else (``max_steps`` actions, never in the region).

Rules 2-4 need a trace; other agents get 1 and 5-8 (``Trial.outcome``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vaimitate.config import EvalConfig
from vaimitate.data.frames import load_catalog
from vaimitate.navigate.nav.agent import TraceEntry
from vaimitate.navigate.trials import Trial

CLOSURE_M, CLOSURE_DEG = 0.5, 45.0
"""a loop closure whose frames were recorded further apart than this is wrong"""
LOST_M, LOST_SHARE = 1.0, 1 / 3
"""lost: the believed node this far off at more than this share of the views"""


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """a, b: (..., 3) x, y, yaw poses -> (...) distance (m), (...) heading error (deg, 0-180)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    m = np.hypot(a[..., 0] - b[..., 0], a[..., 1] - b[..., 1])
    turn = (a[..., 2] - b[..., 2] + np.pi) % (2 * np.pi) - np.pi  # wrapped to [-pi, pi)
    return m, np.abs(np.degrees(turn))


@dataclass
class GraphTruth:
    """What the evaluator knows about one agent's graph."""

    poses: np.ndarray
    """(F, 3) recorded pose of each memory frame"""
    pairs: np.ndarray
    """(E, 2) loop closures"""
    wrong: set[tuple[int, int]] = field(init=False)
    """the wrong closures, both ways round (a path may cross one either way)"""
    wrong_closures: int = field(init=False)

    def __post_init__(self) -> None:
        m, deg = pose_error(self.poses[self.pairs[:, 0]], self.poses[self.pairs[:, 1]])
        bad = self.pairs[(m > CLOSURE_M) | (deg > CLOSURE_DEG)]
        self.wrong_closures = len(bad)
        self.wrong = {(int(i), int(j)) for i, j in bad} | {(int(j), int(i)) for i, j in bad}

    @property
    def precision(self) -> float | None:
        """1 - share of wrong closures; None for a graph without closures."""
        n = len(self.pairs)
        return round(1 - self.wrong_closures / n, 4) if n else None


def graph_truths(agents: list[Any]) -> list[GraphTruth | None]:
    """Per agent, its graph's truth (None for an agent without ``trace`` and ``memory.source``);
    each dataset's catalog is loaded once."""
    poses: dict[Path, np.ndarray] = {}
    out: list[GraphTruth | None] = []
    for agent in agents:
        memory = getattr(agent, "memory", None)
        source = getattr(memory, "source", None)
        if not hasattr(agent, "trace") or source is None:
            out.append(None)
            continue
        if source not in poses:
            poses[source] = np.asarray(load_catalog(source).pose)
        if len(poses[source]) != len(memory.feats):
            raise ValueError(f"{source} has {len(poses[source])} frames, the graph has another")
        out.append(GraphTruth(poses[source], np.asarray(memory.pairs).reshape(-1, 2)))
    return out


def _followed_wrong(trace: list[TraceEntry], truth: GraphTruth) -> list[dict]:
    """The wrong closures the agent followed: a plan at view s crosses one, and at a view after
    s, up to its next plan, it believed it was at a node past the crossing."""
    out = []
    plans = [s for s, e in enumerate(trace) if len(e["plan"]) > 1]
    if not plans:
        return []
    for s, nxt in zip(plans, [*plans[1:], len(trace) - 1], strict=True):
        path = trace[s]["plan"]
        later = {trace[j]["node"] for j in range(s + 1, nxt + 1)}
        for h, hop in enumerate(zip(path[:-1], path[1:], strict=True)):
            if hop in truth.wrong and later & set(path[h + 1 :]):
                m, deg = pose_error(truth.poses[hop[0]], truth.poses[hop[1]])
                far = {"m": round(float(m), 3), "deg": round(float(deg), 1)}
                out.append({"step": s, "from": hop[0], "to": hop[1], **far})
                break  # one crossing explains this plan
    return out


def _graph_part(
    trial: Trial, goal: np.ndarray, cfg: EvalConfig, trace: list[TraceEntry], truth: GraphTruth
) -> dict[str, Any]:
    """The trace against the truth: goal nodes, per-view node error, followed wrong closures."""
    goals = list(dict.fromkeys(g for e in trace for g in e["goal_nodes"]))
    gm, gdeg = pose_error(truth.poses[goals].reshape(-1, 3), goal)
    traj = np.asarray(trial.trajectory, np.float64)
    nodes = [e["node"] for e in trace]
    error: list[list[float] | None] = []
    for i, n in enumerate(nodes):  # view i was seen at trajectory[i]
        if n is None or i >= len(traj):
            error.append(None)
            continue
        m, deg = pose_error(truth.poses[n], traj[i])
        error.append([round(float(m), 3), round(float(deg), 1)])
    known = [e[0] for e in error if e is not None]
    near = (gm <= cfg.success_m) & (gdeg <= cfg.success_deg)
    # the view the trial ended or began homing at, and why (the trace marks it)
    end = next(((i, e["event"]) for i, e in enumerate(trace) if "event" in e), (None, None))
    return {
        "goal_nodes": [
            {"node": int(g), "m": round(float(m), 3), "deg": round(float(d), 1)}
            for g, m, d in zip(goals, gm, gdeg, strict=True)
        ],
        "goal_localised": bool(near.any()) if goals else None,
        "nodes": nodes,
        "goal_p": [e.get("goal_p") for e in trace],
        "to_goal": [e.get("to_goal") for e in trace],
        "view_to_goal": [e.get("view_to_goal") for e in trace],
        "node_error": error,
        "node_error_mean_m": round(float(np.mean(known)), 3) if known else None,
        "lost_share": round(float(np.mean(np.array(known) > LOST_M)), 3) if known else None,
        "wrong_edges": _followed_wrong(trace, truth),
        "stop_view": end[0],
        "stop_by": end[1],
        "vetoes": sum(1 for e in trace if e.get("veto")),
    }


def diagnose(
    trial: Trial,
    goal: tuple[float, float, float],
    cfg: EvalConfig,
    trace: list[TraceEntry] | None = None,
    truth: GraphTruth | None = None,
) -> dict[str, Any]:
    """The trial's diagnosis dict (fields and cause rules: the module docstring)."""
    g = np.asarray(goal, np.float64)
    m, deg = pose_error(np.asarray(trial.trajectory, np.float64).reshape(-1, 3), g)
    inside = np.flatnonzero((m <= cfg.success_m) & (deg <= cfg.success_deg))
    false_stop = trial.stopped and not trial.success
    out: dict[str, Any] = {
        "reached_without_stopping": trial.reached and not trial.success,
        "entered_at": int(inside[0]) if len(inside) else None,
        "closest_m": round(float(m.min()), 3) if len(m) else None,
        "false_stop_m": trial.final_m if false_stop else None,
        "false_stop_deg": trial.final_deg if false_stop else None,
    }
    cause = trial.outcome
    if trace and truth is not None:
        out.update(_graph_part(trial, g, cfg, trace, truth))
        if trial.success:
            pass
        elif out["goal_localised"] is False:
            cause = "goal mis-localised"
        elif any(w["m"] > LOST_M for w in out["wrong_edges"]):
            cause = "wrong edge taken"
        elif out["lost_share"] is not None and out["lost_share"] > LOST_SHARE:
            cause = "lost on the way"
    return {"cause": cause, **out}
