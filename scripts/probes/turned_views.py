"""Turned-view probe: would a stop that also turns in place and matches the turned views against
the goal's own turned neighbours tell the success region better than the single view?

    .venv/bin/python scripts/probes/turned_views.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/px-dev5/execute_macro_stop_p_1.0
    .venv/bin/python scripts/probes/turned_views.py runs/px-ours-s1/checkpoints/last.ckpt \
        results/px-dev9-s1/stop_p_1.0 --turns -6 -3 3 6 --window 30 --radius 0.05

A proposed next step for the stop (docs/nav-study.md, rounds 3 and 7): at a candidate stop the
agent turns in place (±15° and ±30° by default; round 7: ±45° and ±90°), and each turned
view is scored against a frame of the dataset taken at a goal node's position with the same
turn. Those frames are found without a pose:
within a goal node's segment, odometry (learn/odometry.py) says which frames are at the node's
position with the heading turned by j × 15°. Here the turned views are rendered at the
stop-disabled dev run's poses (what the agent would see if it turned there; pose truth only
simulates the turn and labels the views). Per view: the straight score P(same place | view,
goal) (the positive control: it reproduces the trace), the mean of the turned scores, and
their combination; for each, the AUC of "inside the region" and the best rule "score >= p and
view_to_goal <= hops" scored exactly as comparators.py does (the turning's extra actions are
ignored, so this is an upper bound for the scan).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig, NavConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.odometry import catalog_odometry
from vaimitate.learn.reach_stage import view_features
from vaimitate.navigate.nav_build import data_folder, make_nav_agent
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from common import nav_run, stop_run_parser  # noqa: E402
from comparators import best_rule  # noqa: E402
from stop_rule import auc, inside  # noqa: E402

TURNS = (-2, -1, 1, 2)
"""turns of 15° (left positive) the scan looks at by default (round 3's probe; ``--turns``)"""


def turned_neighbours(
    odo: np.ndarray,
    segment: np.ndarray,
    node: int,
    turn_deg: float,
    turns: tuple[int, ...] = TURNS,
    window: int = 12,
    radius_m: float = 1e-3,
) -> dict:
    """{j: frame} of ``node``'s segment within ``window`` frames and ``radius_m`` of its
    position (by odometry), turned j steps (j in ``turns``; headings compared modulo 360°)."""
    out = {}
    for m in range(max(0, node - window), min(len(odo), node + window + 1)):
        if segment[m] != segment[node] or m == node:
            continue
        if np.hypot(*(odo[m, :2] - odo[node, :2])) > radius_m:
            continue
        d = (odo[m, 2] - odo[node, 2] + math.pi) % (2 * math.pi) - math.pi
        j = d / math.radians(turn_deg)
        if abs(j - round(j)) < 1e-3 and round(j) in turns:
            out.setdefault(int(round(j)), m)
    return out


def main() -> None:
    ap = stop_run_parser(__doc__)
    ap.add_argument("--turns", type=int, nargs="+", default=list(TURNS), help="15° steps")
    ap.add_argument("--window", type=int, default=12, help="frames either side of a goal node")
    ap.add_argument("--radius", type=float, default=1e-3, help="metres from the node (odometry)")
    args = ap.parse_args()
    turns = tuple(args.turns)
    eps, goals, trials = nav_run(args.run, args.episodes)
    system = load_system(args.checkpoint)
    agent = make_nav_agent(system, args.checkpoint, NavConfig())
    cat = load_catalog(data_folder(args.checkpoint, NavConfig()))
    odo = catalog_odometry(cat)
    turn = float(system.env["config"]["turn_step_deg"])
    cfg = EvalConfig()
    scores: dict[str, list[np.ndarray]] = {"straight": [], "turned": [], "all": []}
    ins, err, found = [], [], 0
    with world_from_description(system.env) as world:
        targets = {}
        for name, ep in eps.items():
            goal = to_model_view(world.camera.render(*ep.goal)[None])[0]
            agent.reset(goal, np.random.default_rng(0))
            by_turn: dict[int, list[int]] = {}
            for g in agent.goal_nodes:
                near = turned_neighbours(odo, cat.segment, g, turn, turns, args.window, args.radius)
                for j, m in near.items():
                    by_turn.setdefault(j, []).append(m)
            targets[name] = (agent.u_goal, by_turn)
            found += len(by_turn)
        for t in trials:
            u_goal, by_turn = targets[t["episode"]]
            poses = np.asarray(t["trajectory"][: len(t["diagnosis"]["goal_p"])], np.float64)
            u = view_features(system, agent.scorer.heads, render(world, poses, 0.0))
            straight = agent.scorer.near(u, np.repeat(u_goal[None], len(u), 0))
            err.append(np.abs(straight - np.asarray(t["diagnosis"]["goal_p"])[:, 0]))
            turned = []
            for j, frames in by_turn.items():
                uj = view_features(system, agent.scorer.heads, render(world, poses, j * turn))
                best = np.max(
                    [
                        agent.scorer.near(uj, np.repeat(agent.u[m][None], len(uj), 0))
                        for m in frames
                    ],
                    axis=0,
                )
                turned.append(best)
            mean_turned = np.mean(turned, axis=0) if turned else straight
            scores["straight"].append(straight)
            scores["turned"].append(mean_turned)
            scores["all"].append((straight + len(turned) * mean_turned) / (1 + len(turned)))
            ins.append(inside(t, goals[t["episode"]], cfg)[: len(u)])
    print(
        f"positive control: straight vs trace |dP| median {np.median(np.concatenate(err)):.4f}; "
        f"turned goal frames found for {found} of {len(turns) * len(eps)} (episode, turn) pairs"
    )
    flat_in = np.concatenate(ins)
    oracle = sum(int(i.any()) for i in ins)
    print(f"{len(trials)} trials, oracle {oracle}")
    for name, s in scores.items():
        wins, p, h = best_rule(trials, goals, s)
        print(
            f"{name:9s} AUC {auc(flat_in, np.concatenate(s)):.3f}  best rule "
            f"{wins}/{len(trials)} (p {p:.3f}, hops {h})"
        )
    # both at once: the straight view past p1 (today's stop) and the turned views past p2
    best = (0, 0.0, 0.0, 0.0)
    for p1 in (0.2, 0.3, 0.4, 0.5, 0.6):
        pairs = zip(scores["straight"], scores["turned"], strict=True)
        gated = [np.where(a >= p1, b, -1.0) for a, b in pairs]
        wins, p2, h = best_rule(trials, goals, gated)
        best = max(best, (wins, p1, p2, h))
    print(
        f"straight >= p1 and turned >= p2: {best[0]}/{len(trials)} (p1 {best[1]}, p2 "
        f"{best[2]:.3f}, hops {best[3]})"
    )


def render(world, poses: np.ndarray, turn_deg: float) -> np.ndarray:
    """(V, 3) poses -> (V, 42, 42) the views there with the heading turned by ``turn_deg``."""
    turn = math.radians(turn_deg)
    return to_model_view(np.stack([world.camera.render(x, y, yaw + turn) for x, y, yaw in poses]))


if __name__ == "__main__":
    main()
