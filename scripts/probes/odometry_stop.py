"""Odometry-stop probe: does the graph's own odometry, from the located node to the goal node
along the plan, tell the early stops beside the goal from the stops inside it?

    .venv/bin/python scripts/probes/odometry_stop.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/px-dev6/stop_p_1.0

At the default's early stops on dev the located node is where the robot is (median position
error about 0.15 m), 0.5-0.8 m from the goal, and its plan to the goal's nodes costs 20-160:
one or more loop closures and some recorded actions. Each edge of the graph carries a known
motion (a recorded forward step of ``forward_step_m``, a turn of ``turn_step_deg``; a no-op and a
loop closure none), so composing them along the plan gives the goal node's offset from the
located node with no pose read: exact within one segment, off by each closure's error across
segments. A stop could then also ask that offset to be small.

For each view of a stop-disabled run the probe walks the plan from the trace's located node to
a goal node (the graph's costs, without the trial's failed edges) and composes the offset. It
prints the offset's error against the recorded poses by closures crossed (the positive control:
0 closures must give 0), then scores rules "P(same place) >= p and view_to_goal <= hops and
offset <= r" exactly on the run's trajectories (stop_rule.py's scoring): r = inf is the agent's
rule, and must reproduce the run's count with the stop at p = 0.4, hops = 10.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig, NavConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.fit import load_system
from vaimitate.navigate.memory import SAME_PLACE, TopoMemory
from vaimitate.navigate.nav_build import data_folder, make_nav_agent

sys.path.insert(0, str(Path(__file__).parent))
from common import in_frame, nav_run, stop_run_parser  # noqa: E402
from stop_rule import inside, outcome, run_of  # noqa: E402


def plan_offset(
    graph: TopoMemory, node: int, to_goal: np.ndarray, step_m: float, turn_deg: float
) -> tuple[np.ndarray, int, int]:
    """The goal node's pose (x ahead, y left, yaw rad) in the frame of ``node``, composed from
    the edges' recorded motions along the cheapest path, the goal node reached and the closures
    crossed (a SAME_PLACE edge between frames of different moments)."""
    _, visited = graph.walk(node, to_goal, 400)
    x = y = yaw = 0.0
    closures = 0
    for a, b in zip(visited[:-1], visited[1:], strict=False):
        lo, hi = graph.cost.indptr[a], graph.cost.indptr[a + 1]
        e = lo + int(np.flatnonzero(graph.cost.indices[lo:hi] == b)[0])
        label = int(graph.label[e])
        if label == 0:
            x, y = x + step_m * math.cos(yaw), y + step_m * math.sin(yaw)
        elif label in (1, 2):
            yaw += math.radians(turn_deg) * (1 if label == 2 else -1)
        elif label == SAME_PLACE and abs(a - b) != 1:
            closures += 1
    return np.array([x, y, yaw]), visited[-1], closures


def main() -> None:
    args = stop_run_parser(__doc__).parse_args()
    system = load_system(args.checkpoint)
    # the run's own nav settings (an older run lacks the newer keys: their defaults then)
    ran = json.loads((args.run / "summary.json").read_text())["config"]["nav"]
    known = {f.name for f in dataclasses.fields(NavConfig)}
    cfg = NavConfig(**{k: v for k, v in ran.items() if k in known and k != "stop_p"})
    if "closures_per_frame" not in ran:  # before the per-frame limit existed
        cfg = dataclasses.replace(cfg, closures_per_frame=0)
    ecfg = EvalConfig()
    env = system.env["config"]
    step_m, turn_deg = float(env["forward_step_m"]), float(env["turn_step_deg"])
    agent = make_nav_agent(system, args.checkpoint, cfg)
    graph = agent.memory
    poses = np.asarray(load_catalog(data_folder(args.checkpoint, cfg)).pose, np.float64)
    _, goals, trials = nav_run(args.run, args.episodes)
    per_trial, errs = [], {0: [], 1: [], 2: []}
    for t in trials:
        d = t["diagnosis"]
        to_goal = graph.cost_to(np.array([g["node"] for g in d["goal_nodes"]]))
        off = np.full(len(d["goal_p"]), np.inf)
        for v, node in enumerate(d["nodes"][: len(off)]):
            if node is None or not np.isfinite(to_goal[node]):
                continue
            est, end, closures = plan_offset(graph, node, to_goal, step_m, turn_deg)
            off[v] = math.hypot(est[0], est[1])
            true = in_frame(poses[end][None], poses[node])[0]
            errs[min(closures, 2)].append(math.hypot(*(est[:2] - true[:2])))
        per_trial.append(off)
    for k, e in errs.items():
        if e:
            label = f"{k}{'+' if k == 2 else ''} closures"
            print(
                f"offset error, {label}: median {np.median(e):.3f} m, p90 "
                f"{np.quantile(e, 0.9):.3f} m over {len(e)} views"
            )
    rows = []
    for p in (0.3, 0.4, 0.5):
        for hops in (10.0, np.inf):
            for r in (0.2, 0.3, 0.4, 0.5, 0.7, 1.0, np.inf):
                wins = false = 0
                for t, off in zip(trials, per_trial, strict=True):
                    dg = t["diagnosis"]
                    gp = np.asarray(dg["goal_p"], float)[:, 0]
                    vc = np.array([np.inf if c is None else c for c in dg["view_to_goal"]])
                    ok = inside(t, goals[t["episode"]], ecfg)
                    w, f = outcome(run_of((gp >= p) & (vc <= hops) & (off <= r), 1), ok)
                    wins, false = wins + w, false + f
                rows.append((wins, false, p, hops, r))
    print(f"{len(trials)} trials; rules: successes false-stops  p  view hops  offset <= r (m)")
    for w, f, p, hops, r in sorted(rows, key=lambda x: (-x[0], x[1]))[:20]:
        print(f"{w:4d} {f:4d}   {p:.1f} {hops:5} {r:5}")
    base = [r for r in rows if r[2] == 0.4 and r[3] == 10.0 and r[4] == np.inf][0]
    print(
        f"the agent's rule (p 0.4, hops 10, no offset test): {base[0]} successes, {base[1]} false"
    )


if __name__ == "__main__":
    main()
