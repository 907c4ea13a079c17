"""Where round 9's arrival misses (round 11): the end of each arrival's homing, split into the
parts that put it there.

    .venv/bin/python scripts/probes/arrive_errors.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/nav/px-ours-s0-dev-r8 --episodes dev

Arrival (``nav.arrive_*``) takes the view's best node n as the robot's pose on the metric map
and drives the map's way from n to the goal's place. On a run with arrival off (as
map_arrive.py and map_confirm.py read one) it fires at the first view t where it holds; the
robot is put at that view's logged pose R in the room and runs the homing. Against the true
goal pose G, where the homing ends is an exact sum of four parts (metres, world frame):

- ``loc``: the robot is not at n: R ⊕ D against n's true pose ⊕ D, where D is the map's
  move from n to the goal's place (a heading error swings the whole move);
- ``map``: the map's move against the true one from n to the goal nodes' true place;
- ``attach``: the goal nodes' true place (their median position, the best one's heading)
  against G: the goal's localisation;
- ``exec``: where the homing in the room ended against R ⊕ D: its tolerance, turns of 15°,
  a bump.

The four add up to the end's error vector exactly (printed as a positive control: the largest
gap between their sum and the measured end). The simulator's truth is the report's only use
here: the agent reads views, the map and its moves.
"""

from __future__ import annotations

import itertools
import math
import sys
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig
from vaimitate.data.frames import load_catalog
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.navigate.map_home import goal_place, homing_moves
from vaimitate.navigate.trials import wilson
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from common import in_frame, nav_run, stop_run_parser  # noqa: E402
from map_arrive import fires, map_agent, views  # noqa: E402
from map_home import home  # noqa: E402

PARTS = ("loc", "map", "attach", "exec")


def compose(origin: np.ndarray, rel: np.ndarray) -> np.ndarray:
    """origin: (3,) a world pose, rel: (3,) a pose in its frame -> (3,) that pose in the world."""
    c, s = math.cos(origin[2]), math.sin(origin[2])
    return np.r_[origin[0] + c * rel[0] - s * rel[1], origin[1] + s * rel[0] + c * rel[1],
                 origin[2] + rel[2]]  # fmt: skip


def split(
    robot: np.ndarray,
    node_true: np.ndarray,
    node_map: np.ndarray,
    goal_map: np.ndarray,
    goal_nodes_true: np.ndarray,
    goal: np.ndarray,
    end: np.ndarray,
) -> dict[str, np.ndarray]:
    """(3,) poses -> the four parts of ``end - goal`` (each (2,) in metres, world frame), as in
    the module docstring; they telescope: R ⊕ D - n ⊕ D, n ⊕ D - place, place - G, end - R ⊕ D."""
    move = in_frame(goal_map[None], node_map)[0]  # D: the map's move from n to the goal's place
    aimed = compose(robot, move)
    from_node = compose(node_true, move)
    return {
        "loc": aimed[:2] - from_node[:2],
        "map": from_node[:2] - goal_nodes_true[:2],
        "attach": goal_nodes_true[:2] - goal[:2],
        "exec": end[:2] - aimed[:2],
    }


def place_k(pose: np.ndarray, part: np.ndarray, gn: list[int], k: int) -> np.ndarray:
    """The goal's map place from its best k nodes (0: all of them, as goal_place)."""
    return goal_place(pose, part, gn[:k] if k > 0 else gn)


def main() -> None:
    ap = stop_run_parser(__doc__)
    ap.add_argument("--r", type=float, default=0.5, help="nav.arrive_m")
    ap.add_argument("--p", type=float, default=0.5, help="nav.arrive_p")
    ap.add_argument("--q", type=float, default=0.1, help="nav.arrive_goal_p")
    ap.add_argument(
        "--home-tol",
        type=float,
        nargs="+",
        default=[],
        help="also score arrival's homing to within these (m), the run's map_home_tol first",
    )
    ap.add_argument(
        "--goal-k",
        type=int,
        nargs="+",
        default=[0],
        help="... and the goal's place from its best k nodes (0: all, as now), where arrival "
        "fires (within r of it) and where it homes",
    )
    args = ap.parse_args()
    system, cfg, agent = map_agent(args.checkpoint, args.run)
    pose, part = agent.map_pose, agent.map_part
    truth = np.asarray(load_catalog(agent.memory.source).pose, np.float64)  # the report's only use
    eps, goals_pose, trials = nav_run(args.run, args.episodes)
    ecfg = EvalConfig()
    rows_out, gap, scored = [], 0.0, []
    with world_from_description(system.env) as world:

        def homed(trial: dict, t: int, node: int, place: np.ndarray, tol: float):
            """Arrival's homing run in the room from view t: (success, end pose)."""
            moves = homing_moves(pose[node], place, agent.step_m, agent.turn_deg, tol)
            world.robot.set_pose(*trial["trajectory"][t])
            taken = home(world, moves)
            end = np.asarray(world.pose, np.float64)
            m, deg = pose_error(end[None], goals_pose[trial["episode"]])
            ok = m[0] <= ecfg.success_m and deg[0] <= ecfg.success_deg
            return bool(ok and t + taken < ecfg.max_steps), end

        for trial in trials:
            ep, goal = eps[trial["episode"]], goals_pose[trial["episode"]]
            goal_view = world.camera.render(*ep.goal)
            g = goal_view if agent.reads_rgb else to_model_view(goal_view[None])[0]
            rows = views(agent, world, trial, g)
            gn = [x["node"] for x in trial["diagnosis"]["goal_nodes"]]
            grid = {}
            for k, tol in itertools.product(args.goal_k, args.home_tol or [cfg.map_home_tol]):
                place = place_k(pose, part, gn, k)
                near = rows.copy()
                nodes = rows[:, 0].astype(int)
                near[:, 3] = np.where(
                    part[nodes] == part[gn[0]],
                    np.hypot(*(pose[nodes, :2] - place[:2]).T),
                    np.inf,
                )
                tk = fires(near, args.r, args.p, args.q, 1)
                grid[k, tol] = (
                    bool(trial["success"])
                    if tk is None
                    else homed(trial, tk, int(rows[tk, 0]), place, tol)[0]
                )
            scored.append(grid)
            t = fires(rows, args.r, args.p, args.q, 1)
            if t is None:
                continue
            node, place = int(rows[t, 0]), goal_place(pose, part, gn)
            same = np.asarray(gn)[part[gn] == part[gn[0]]]
            true_place = np.r_[np.median(truth[same, :2], 0), truth[gn[0], 2]]
            robot = np.asarray(trial["trajectory"][t], np.float64)
            ok, end = homed(trial, t, node, place, cfg.map_home_tol)
            m, deg = pose_error(end[None], goal)
            parts = split(robot, truth[node], pose[node], place, true_place, goal, end)
            gap = max(gap, float(np.abs(sum(parts.values()) - (end[:2] - goal[:2])).max()))
            node_off = float(np.hypot(*(truth[node, :2] - robot[:2])))
            yaw_off = abs(
                math.degrees((truth[node, 2] - robot[2] + math.pi) % (2 * math.pi) - math.pi)
            )
            rows_out.append((trial["episode"], t, ok, m[0], deg[0], node_off, yaw_off, parts))
    print("successes by the goal's place (best k nodes; 0: all) and arrival's homing tolerance:")
    for key in scored[0]:
        wins = sum(g[key] for g in scored)
        lo, hi = wilson(wins, len(scored))
        gained = sum(g[key] and not g[next(iter(g))] for g in scored)
        lost = sum(g[next(iter(g))] and not g[key] for g in scored)
        print(
            f"  k {key[0]} tol {key[1]}: {wins} [{lo:.2f}, {hi:.2f}] vs the first +{gained} -{lost}"
        )
    print(
        f"{args.run}: arrival fired in {len(rows_out)} of {len(trials)} trials; the parts' sum "
        f"against the measured end: at most {gap:.1e} m"
    )
    print(
        "episode view  ok  end m  end deg  node off m / deg   "
        + "  ".join(f"{p:>6}" for p in PARTS)
    )
    for ep, t, ok, m, deg, off, yaw, parts in rows_out:
        if not ok:
            norms = "  ".join(f"{np.hypot(*parts[p]):6.2f}" for p in PARTS)
            print(f"{ep:>7} {t:4d}   no  {m:5.2f}  {deg:7.1f}  {off:6.2f} / {yaw:5.1f}   {norms}")
    for label, want in (("failures", False), ("successes", True)):
        sel = [r for r in rows_out if r[2] is want]
        if sel:
            med = "  ".join(f"{np.median([np.hypot(*r[7][p]) for r in sel]):6.2f}" for p in PARTS)
            print(f"median over {len(sel)} {label}: end {np.median([r[3] for r in sel]):.2f} m, "
                  f"{np.median([r[4] for r in sel]):.1f} deg; parts {med}")  # fmt: skip


if __name__ == "__main__":
    main()
