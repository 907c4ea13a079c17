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

import math
import sys
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.odometry import catalog_odometry
from vaimitate.navigate import posegraph
from vaimitate.navigate.memory import OFFSET_ACTIONS, TopoMemory
from vaimitate.navigate.nav_build import data_folder, make_nav_agent

sys.path.insert(0, str(Path(__file__).parent))
from common import in_frame, nav_run, run_nav_config, stop_run_parser  # noqa: E402
from stop_rule import inside, outcome, run_of  # noqa: E402


def plan_offset(
    graph: TopoMemory, node: int, to_goal: np.ndarray, step_m: float, turn_deg: float
) -> tuple[np.ndarray, int, int]:
    """The goal node's pose (x ahead, y left, yaw rad) in the frame of ``node`` along the
    cheapest path (``TopoMemory.offset``, what ``nav.stop_offset_m`` reads), the goal node
    reached and the loop closures crossed (hops between frames that are not neighbours)."""
    _, visited = graph.walk(node, to_goal, OFFSET_ACTIONS)
    closures = sum(abs(a - b) != 1 for a, b in zip(visited[:-1], visited[1:], strict=False))
    return np.array(graph.offset(node, to_goal, step_m, turn_deg)), visited[-1], closures


MAP_RULES = [
    f"{a} to {g}"
    for a in ("node", "dead-reckoned")
    for g in ("nearest goal node", "best goal node", "goal nodes' mean")
]
"""where the agent is on the map, and where the goal is"""


def map_quality(mapped: np.ndarray, part: np.ndarray, true: np.ndarray, kept: np.ndarray) -> str:
    """The map against the recorded poses (diagnosis only): the largest connected set moved
    rigidly onto them (Procrustes), its frames' position errors, and the distance error of
    frame pairs truly under 1.5 m apart (what a stop test reads)."""
    big = part == np.bincount(part).argmax()
    est, tru = mapped[big, :2] - mapped[big, :2].mean(0), true[big, :2] - true[big, :2].mean(0)
    u, _, vt = np.linalg.svd(est.T @ tru)
    err = np.hypot(*((est @ (u @ vt)) - tru).T)
    rng = np.random.default_rng(0)
    a, b = rng.choice(np.flatnonzero(big), (2, 200_000))
    dt = np.hypot(*(true[a, :2] - true[b, :2]).T)
    de = np.abs(np.hypot(*(mapped[a, :2] - mapped[b, :2]).T) - dt)[dt < 1.5]
    return (
        f"map: {kept.sum()} of {len(kept)} closures kept, largest set {big.mean():.1%} of the "
        f"frames; position error median {np.median(err):.3f} m, p90 {np.quantile(err, 0.9):.3f} "
        f"m; distance error of pairs under 1.5 m median {np.median(de):.3f} m, p90 "
        f"{np.quantile(de, 0.9):.3f} m ({len(de)} pairs)"
    )


def own_moves(traj: np.ndarray, step_m: float, turn_deg: float) -> np.ndarray:
    """(V-1,) the action each step of a trial took as it moved (0 forward, 1 right, 2 left,
    3 none: a no-op or a blocked move, which the bumper tells the agent): what the agent knows
    it did, recovered from the trajectory because trials.json keeps no action log."""
    d = np.hypot(*(traj[1:, :2] - traj[:-1, :2]).T)
    turn = np.degrees((traj[1:, 2] - traj[:-1, 2] + np.pi) % (2 * np.pi) - np.pi)
    out = np.full(len(d), 3)
    out[d > step_m / 2] = 0
    out[(d <= step_m / 2) & (turn < -turn_deg / 2)] = 1
    out[(d <= step_m / 2) & (turn > turn_deg / 2)] = 2
    return out


def step(pose: np.ndarray, action: int, step_m: float, turn_deg: float) -> np.ndarray:
    """pose (3,) moved by one action."""
    x, y, yaw = pose
    if action == 0:
        return np.array([x + step_m * math.cos(yaw), y + step_m * math.sin(yaw), yaw])
    if action in (1, 2):
        return np.array([x, y, yaw + math.radians(turn_deg) * (1 if action == 2 else -1)])
    return pose


def main() -> None:
    args = stop_run_parser(__doc__).parse_args()
    system = load_system(args.checkpoint)
    # the run's own nav settings (an older run lacks the newer keys: their defaults then)
    cfg = run_nav_config(args.run)  # the graph the run planned on
    ecfg = EvalConfig()
    env = system.env["config"]
    step_m, turn_deg = float(env["forward_step_m"]), float(env["turn_step_deg"])
    agent = make_nav_agent(system, args.checkpoint, cfg)
    graph = agent.memory
    _, goals, trials = nav_run(args.run, args.episodes)
    cat = load_catalog(data_folder(args.checkpoint, cfg))
    mapped, part, kept = posegraph.solve(
        catalog_odometry(cat), cat.segment, np.asarray(graph.pairs)
    )
    print(map_quality(mapped, part, np.asarray(cat.pose, np.float64), kept))
    per_trial, per_map, errs = [], [], {0: [], 1: [], 2: []}
    for t in trials:
        d = t["diagnosis"]
        gn = np.array([g["node"] for g in d["goal_nodes"]])
        to_goal = graph.cost_to(gn)
        off = np.full(len(d["goal_p"]), np.inf)
        on_map = {k: np.full(len(d["goal_p"]), np.inf) for k in MAP_RULES}
        moved = own_moves(np.asarray(t["trajectory"], float), step_m, turn_deg)
        here, last = None, None
        for v, node in enumerate(d["nodes"][: len(off)]):
            if node is None:
                continue
            if node != last:  # re-localised: the map pose of the node
                here, last = mapped[node].copy(), node
            elif v > 0:  # the same node: dead-reckon the agent's own last action from it
                here = step(here, moved[v - 1], step_m, turn_deg)
            same = gn[part[gn] == part[node]]  # goal nodes on the node's map
            if len(same):
                at = {"node": mapped[node, :2], "dead-reckoned": here[:2]}
                goal = {
                    "nearest goal node": mapped[same, :2],
                    "best goal node": mapped[same[:1], :2],
                    "goal nodes' mean": mapped[same, :2].mean(0, keepdims=True),
                }
                for k in MAP_RULES:
                    a, g = k.split(" to ")
                    on_map[k][v] = np.hypot(*(goal[g] - at[a]).T).min()
            if not np.isfinite(to_goal[node]):
                continue
            est, end, closures = plan_offset(graph, node, to_goal, step_m, turn_deg)
            off[v] = math.hypot(est[0], est[1])
            true = in_frame(cat.pose[end][None].astype(float), cat.pose[node].astype(float))[0]
            errs[min(closures, 2)].append(math.hypot(*(est[:2] - true[:2])))
        per_trial.append(off)
        per_map.append(on_map)
    for k, e in errs.items():
        if e:
            label = f"{k}{'+' if k == 2 else ''} closures"
            print(
                f"offset error, {label}: median {np.median(e):.3f} m, p90 "
                f"{np.quantile(e, 0.9):.3f} m over {len(e)} views"
            )
    rows = []
    kinds = [("plan", per_trial)] + [(k, [m[k] for m in per_map]) for k in MAP_RULES]
    for kind, dists in kinds:
        for p in (0.3, 0.4, 0.5):
            for hops in (10.0, np.inf):
                for r in (0.2, 0.3, 0.4, 0.5, 0.7, 1.0, np.inf):
                    wins = false = 0
                    for t, off in zip(trials, dists, strict=True):
                        dg = t["diagnosis"]
                        gp = np.asarray(dg["goal_p"], float)[:, 0]
                        vc = np.array([np.inf if c is None else c for c in dg["view_to_goal"]])
                        ok = inside(t, goals[t["episode"]], ecfg)
                        w, f = outcome(run_of((gp >= p) & (vc <= hops) & (off <= r), 1), ok)
                        wins, false = wins + w, false + f
                    rows.append((wins, false, p, hops, r, kind))
    print(f"{len(trials)} trials; rules: successes false-stops  p  view hops  offset <= r (m)  by")
    for w, f, p, hops, r, kind in sorted(rows, key=lambda x: (-x[0], x[1]))[:20]:
        print(f"{w:4d} {f:4d}   {p:.1f} {hops:5} {r:5}  {kind}")
    for kind, _ in kinds:
        for r in (0.3, 0.5):
            row = [x for x in rows if x[2:] == (0.4, 10.0, r, kind)][0]
            print(f"p 0.4, hops 10, {kind} offset <= {r}: {row[0]} successes, {row[1]} false")
    base = [r for r in rows if r[2] == 0.4 and r[3] == 10.0 and r[4] == np.inf][0]
    print(
        f"the agent's rule (p 0.4, hops 10, no offset test): {base[0]} successes, {base[1]} false"
    )


if __name__ == "__main__":
    main()
