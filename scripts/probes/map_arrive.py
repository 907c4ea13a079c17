"""Map-arrival probe (round 9): where the stop has not fired yet, would homing as soon as the
metric map puts the view's best node near the goal's place end inside the region more often?

    .venv/bin/python scripts/probes/map_arrive.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/nav/px-ours-s0-dev-r8

Round 8's default fails most often by stopping early and by passing through the region
without stopping. Its map (posegraph.py) already knows where the goal's nodes are, and where
the node each view matches is, to about 0.1 m. A variant (``nav.arrive_m`` r, ``arrive_p`` p,
``arrive_goal_p`` q, on k views in a row) fires at the first view, before the trial's own stop,
where the view's best node (P(same place) among the ``localise`` nearest, as the agent finds
it) has P >= p, the head's P(same place) of the view and the goal view is >= q, and the map
puts that node within r of the goal's place; the robot is then put at that view's logged pose
in the real room and runs ``map_home.homing_moves`` (collisions included: a blocked forward
move ends it), and is scored where it ends (over ``max_steps`` in all is a failure). Where the
variant never fires, the trial's outcome stands (or, with ``--turn-nearer``, a stop by the rule
is homed again with ``nav.map_home_turn``: the two round-9 candidates together).

The trial is the agent's own up to the firing view (its trace and trajectory), so the probe is
exact up to re-rendering: every view before the trial's stop (the diagnosis's ``stop_view``) is
rendered again at its logged pose. Positive controls, printed: the re-rendered views' goal
scores against the logged ones (about 0.001 apart), and r = 0 reproduces the run's successes.
Pose truth puts the robot at a pose and labels the end; the agent reads views, the map and its
moves only.
"""

from __future__ import annotations

import dataclasses
import itertools
import sys
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.navigate.map_home import goal_place, homing_moves, plan_home
from vaimitate.navigate.nav_build import make_nav_agent
from vaimitate.navigate.trials import wilson
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from common import nav_run, run_nav_config, stop_run_parser  # noqa: E402
from map_home import home  # noqa: E402


def views(agent, world, trial: dict, goal_view: np.ndarray) -> np.ndarray:
    """(V, 4) per view before the trial's stop: [best node, its P(same place), P(same place)
    of view and goal, the best node's map distance to the goal's place (inf: another part)]."""
    gn = [g["node"] for g in trial["diagnosis"]["goal_nodes"]]
    agent.u_goal, agent.goal_nodes, agent.hits = agent._unit(goal_view), gn, 0
    goal = goal_place(agent.map_pose, agent.map_part, gn)
    stop = trial["diagnosis"]["stop_view"]
    n = len(trial["diagnosis"]["nodes"]) if stop is None else stop
    rows = []
    for t in range(n):
        world.robot.set_pose(*trial["trajectory"][t])
        rgb = world.render()
        u = agent._unit(rgb if agent.reads_rgb else to_model_view(rgb[None])[0])
        agent._goal_score(u)
        node, p = agent._best(u)  # what the agent's arrival reads
        same = agent.map_part[node] == agent.map_part[gn[0]]
        d = np.hypot(*(goal[:2] - agent.map_pose[node, :2])) if same else np.inf
        rows.append((node, p, agent.goal_p[0], d))
    return np.asarray(rows, np.float64).reshape(-1, 4)


def map_agent(checkpoint: Path, run: Path):
    """(system, the run's nav settings, the nav agent built with them and a map), the agent
    searching each view afresh (no trial runs)."""
    system = load_system(checkpoint)
    cfg = run_nav_config(run)
    agent = make_nav_agent(system, checkpoint, cfg)
    assert agent.map_pose is not None, "the run's settings build no map (nav.map_home_max=0)"
    agent._matched = None  # no trial runs: _matches searches each view afresh
    return system, cfg, agent


def fires(rows: np.ndarray, r: float, p: float, q: float, k: int) -> int | None:
    """The first view where the variant holds on ``k`` views in a row, or None."""
    ok = (rows[:, 1] >= p) & (rows[:, 2] >= q) & (rows[:, 3] <= r)
    run = 0
    for t, hit in enumerate(ok):
        run = run + 1 if hit else 0
        if run >= k:
            return t
    return None


def main() -> None:
    ap = stop_run_parser(__doc__)
    ap.add_argument("--r", type=float, nargs="+", default=[0.0, 0.2, 0.35, 0.5, 0.75, 1.0])
    ap.add_argument("--p", type=float, nargs="+", default=[0.5, 0.7, 0.9])
    ap.add_argument("--q", type=float, nargs="+", default=[0.0, 0.1, 0.2])
    ap.add_argument("--k", type=int, nargs="+", default=[1, 2])
    ap.add_argument(
        "--turn-nearer",
        action="store_true",
        help="where a variant does not fire and the stop rule did, stop as nav.map_home_turn "
        "would (re-rendered at the stop view, homed in the room)",
    )
    args = ap.parse_args()
    system, cfg, agent = map_agent(args.checkpoint, args.run)
    step_m, turn_deg = agent.step_m, agent.turn_deg
    eps, goals_pose, trials = nav_run(args.run, args.episodes)
    ecfg = EvalConfig()
    per_trial, drift = [], []
    with world_from_description(system.env) as world:
        for trial in trials:
            ep = eps[trial["episode"]]
            goal_view = world.camera.render(*ep.goal)
            rows = views(
                agent,
                world,
                trial,
                goal_view if agent.reads_rgb else to_model_view(goal_view[None])[0],
            )
            logged = trial["diagnosis"]["goal_p"]
            drift += [abs(rows[t, 2] - logged[t][0]) for t in range(len(rows))]
            per_trial.append(rows)
        outcome: dict[tuple[int, int], bool] = {}

        def ends_inside(trial: dict, t: int, moves: list[int]) -> bool:
            """``moves`` run in the room from the trial's view t: inside the region, in time."""
            world.robot.set_pose(*trial["trajectory"][t])
            taken = home(world, moves)
            m, deg = pose_error(np.asarray([world.pose]), goals_pose[trial["episode"]])
            ok = m[0] <= ecfg.success_m and deg[0] <= ecfg.success_deg
            return bool(ok and t + taken < ecfg.max_steps)

        def homed(i: int, t: int) -> bool:
            """Trial i homing from its view t: inside the region at the end, in time."""
            if (i, t) not in outcome:
                trial, rows = trials[i], per_trial[i]
                node = int(rows[t, 0])
                gn = [g["node"] for g in trial["diagnosis"]["goal_nodes"]]
                goal = goal_place(agent.map_pose, agent.map_part, gn)
                moves = homing_moves(agent.map_pose[node], goal, step_m, turn_deg, cfg.map_home_tol)
                outcome[i, t] = ends_inside(trial, t, moves)
            return outcome[i, t]

        turned = dataclasses.replace(cfg, map_home_turn=True)

        def stopped(i: int) -> bool:
            """Trial i where no variant fired: its own outcome, or (``--turn-nearer``) the stop
            rule's view homed with ``map_home_turn``."""
            trial = trials[i]
            at = trial["diagnosis"]["stop_view"]
            if not args.turn_nearer or trial["diagnosis"]["stop_by"] != "stop":
                return bool(trial["success"])
            if (i, -1) not in outcome:
                world.robot.set_pose(*trial["trajectory"][at])
                rgb = world.render()
                u = agent._unit(rgb if agent.reads_rgb else to_model_view(rgb[None])[0])
                node, _ = agent._best(u)
                gn = [g["node"] for g in trial["diagnosis"]["goal_nodes"]]
                moves = (
                    plan_home(agent.map_pose, agent.map_part, node, gn, turned, step_m, turn_deg)
                    or []
                )  # None: stop at once
                outcome[i, -1] = ends_inside(trial, at, moves)
            return outcome[i, -1]

        print(
            f"{args.run}: {len(trials)} trials, {sum(t['success'] for t in trials)} successes; "
            f"{sum(len(r) for r in per_trial)} views re-rendered, goal score against the trace's: "
            f"median {np.median(drift):.4f}, max {np.max(drift):.4f}"
        )
        print(f"{'variant (r m, p, goal p, k views)':<36} successes [95 % CI]  fired saved spoiled")
        for r, p, q, k in itertools.product(args.r, args.p, args.q, args.k):
            wins = fired = saved = spoiled = 0
            for i, trial in enumerate(trials):
                t = fires(per_trial[i], r, p, q, k)
                was = bool(trial["success"])
                now = stopped(i) if t is None else homed(i, t)
                wins += now
                fired += t is not None
                saved += now and not was
                spoiled += was and not now
            lo, hi = wilson(wins, len(trials))
            print(
                f"r {r:<4} p {p:<3} q {q:<3} k {k:<14} {wins:4d} [{lo:.2f}, {hi:.2f}]"
                f"  {fired:5d} {saved:5d} {spoiled:7d}"
            )


if __name__ == "__main__":
    main()
