"""Map-homing probe: where the stop fires, would driving to the goal's place on the metric map
(navigate/posegraph.py) and turning to its heading end inside the success region more often?

    .venv/bin/python scripts/probes/map_home.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/px-dev7/closures_per_frame_3

The default's dev failures are mostly stops 0.5-0.8 m beside the goal. The exploration's map
(segments placed by their own recorded actions and joined by the graph's loop closures; median
position error about 0.06 m, no pose read) gives every node a pose. So at the stop the agent can
localise its view once (the best of its ``localise`` nearest nodes by P(same place)), take that
node's map pose as its own, and home on the goal's map pose by dead reckoning: turn toward it,
step forward until within ``--tol`` m, turn to its heading, stop. The goal's pose is its best
node's, or (``median``) the median position of its nodes on the same map with the best node's
heading.

For every trial of a nav run that stopped, the robot is put at its stop pose in the real room
and each variant is stepped there (pybullet, collisions included: a blocked step ends the
homing), and scored at the pose it ends on (over ``max_steps`` in all is a failure). Positive
control: "stay" reproduces the successes of a run that stopped at once (round 4's default), and
the run's own variant those of a run that homed (round 8's: the robot is put at the stop view's
pose, the diagnosis's ``stop_view``). ``--turn-nearer`` adds the variants that, where the map
puts the goal nearer than the gate, turn to the goal's heading before stopping (round 9). Pose
truth puts the robot there and labels the end; the agent reads views, the map and its own
actions only.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.odometry import catalog_odometry
from vaimitate.navigate import posegraph
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.navigate.map_home import FORWARD, goal_place, homing_moves
from vaimitate.navigate.nav_build import data_folder, make_nav_agent
from vaimitate.navigate.trials import wilson
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from common import nav_run, run_nav_config, stop_run_parser  # noqa: E402


def home(world, moves: list[int]) -> int:
    """Run ``moves`` in the room, ending at a blocked forward move (the bumper); the moves
    taken."""
    for k, a in enumerate(moves):
        if world.step(a) and a == FORWARD:
            return k + 1
    return len(moves)


def main() -> None:
    ap = stop_run_parser(__doc__)
    ap.add_argument("--tol", type=float, nargs="+", default=[0.2])
    ap.add_argument(
        "--gate",
        type=float,
        nargs="+",
        default=[0.0, 0.25, 0.35],
        help="home only when the map puts the goal farther than this (m); else stay",
    )
    ap.add_argument(
        "--within",
        type=float,
        nargs="+",
        default=[np.inf, 1.0],
        help="... and nearer than this (m): a stop beside the goal, not a look-alike",
    )
    ap.add_argument(
        "--turn-nearer",
        action="store_true",
        help="also the variants that, nearer than the gate, turn to the goal's heading (round 9)",
    )
    ap.add_argument("--verbose", action="store_true", help="print each saved or spoiled trial")
    args = ap.parse_args()
    system = load_system(args.checkpoint)
    cfg = run_nav_config(args.run)  # the graph the run planned on
    agent = make_nav_agent(system, args.checkpoint, cfg)
    agent._matched = None  # no trial runs: _matches searches each view afresh
    cat = load_catalog(data_folder(args.checkpoint, cfg))
    mapped, part, _ = posegraph.solve(
        catalog_odometry(cat), cat.segment, np.asarray(agent.memory.pairs)
    )
    env = system.env["config"]
    step_m, turn_deg = float(env["forward_step_m"]), float(env["turn_step_deg"])
    eps, goals_pose, trials = nav_run(args.run, args.episodes)
    ecfg = EvalConfig()
    stopped = [t for t in trials if t["stopped"]]
    variants = [("stay", "", 0.0, False, 0.0, np.inf, False)] + [
        (f"{g}, tol {tol}{', heading' if al else ''}, {gate}-{w} m{tn}", g, tol, al, gate, w, n)
        for g in ("best node", "median")
        for tol in args.tol
        for al in (False, True)
        for gate in args.gate
        for w in args.within
        for n, tn in [(False, "")] + [(True, ", turn nearer")] * (args.turn_nearer and al)
    ]
    results: dict[str, list[tuple[bool, bool, int]]] = {v[0]: [] for v in variants}
    localised = []
    with world_from_description(system.env) as world:
        for t in stopped:
            gn = np.array([g["node"] for g in t["diagnosis"]["goal_nodes"]])
            targets = {"best node": mapped[gn[0]], "median": goal_place(mapped, part, gn)}
            # a run that homed (round 8's default) stopped at its stop view, then moved
            at = t["diagnosis"].get("stop_view")
            at = t["steps"] if at is None else at
            start = t["trajectory"][at]
            was = bool(t["success"])
            for name, g, tol, al, gate, within, nearer in variants:
                world.robot.set_pose(*start)
                taken = 0
                if g:
                    u = agent._unit(to_model_view(world.render()[None])[0])
                    found, p = agent._matches(u)  # what the agent's stop localises with
                    node = int(found[int(np.argmax(p))])
                    if name == variants[1][0]:
                        m, deg = pose_error(cat.pose[node].astype(float), np.asarray(start))
                        localised.append((float(m), float(deg)))
                    dist = np.hypot(*(targets[g][:2] - mapped[node, :2]))
                    if part[node] == part[gn[0]] and gate < dist < within:
                        moves = homing_moves(mapped[node], targets[g], step_m, turn_deg, tol, al)
                        taken = home(world, moves)
                    elif part[node] == part[gn[0]] and nearer and dist <= gate:
                        # inside already, the map says: turn to the goal's heading, no step
                        moves = homing_moves(mapped[node], targets[g], step_m, turn_deg, 9.0)
                        taken = home(world, moves)
                m, deg = pose_error(np.asarray([world.pose], np.float64), goals_pose[t["episode"]])
                ok = bool(m[0] <= ecfg.success_m and deg[0] <= ecfg.success_deg)
                over = at + taken > ecfg.max_steps
                results[name].append((was, ok and not over, taken))
                if args.verbose and g and was != (ok and not over) and "median" in name:
                    m0, d0 = pose_error(np.asarray([start], float), goals_pose[t["episode"]])
                    est = np.hypot(*(targets[g][:2] - mapped[node, :2]))
                    print(
                        f"  {'saved' if ok else 'spoiled'}: {name}; {t['episode']} from "
                        f"{m0[0]:.2f} m {d0[0]:.0f} deg to {m[0]:.2f} m {deg[0]:.0f} deg; map "
                        f"said {est:.2f} m; P {t['diagnosis']['goal_p'][-1][0]:.2f}; "
                        f"{taken} actions"
                    )
    loc = np.array(localised)
    print(
        f"{args.run}: {len(stopped)} stopped trials of {len(trials)}, "
        f"{sum(t['success'] for t in stopped)} successes; the stop view's node against the "
        f"robot: median {np.median(loc[:, 0]):.3f} m, {np.median(loc[:, 1]):.1f} deg"
    )
    print(
        f"{'variant (goal, tol, heading, map distance)':<44} successes "
        f"[95 % CI of {len(trials)}]  saved  spoiled  actions"
    )
    for name, rows in results.items():
        r = np.array(rows, dtype=float)
        k = int(r[:, 1].sum())
        lo, hi = wilson(k, len(trials))
        saved = int(((r[:, 1] == 1) & (r[:, 0] == 0)).sum())
        spoiled = int(((r[:, 1] == 0) & (r[:, 0] == 1)).sum())
        print(
            f"{name:<44} {k:4d} [{lo:.2f}, {hi:.2f}]  {saved:5d}  {spoiled:7d}  "
            f"{r[:, 2].mean():6.1f}"
        )


if __name__ == "__main__":
    main()
