"""Arrival confirmed by dead reckoning (round 10): does arrival on the metric map end inside the
region more often when the view's best node must agree with an earlier confident match carried
forward by the agent's own moves?

    .venv/bin/python scripts/probes/map_confirm.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/nav/px-ours-s0-dev-r8

Round 9's arrival (``nav.arrive_*``) fires at the first view whose best node is sure enough and
which the map puts within ``arrive_m`` of the goal's place; its failures are early stops where
the robot was not there. This probe first says why, from the simulator's truth (the report's
only use of it): at each firing view, how far the best node's recorded pose was from the robot
(a look-alike when over ``LOOKALIKE_M``), and how far the homing ended from the goal.

Then a variant: arrival also asks for a *confirming fix* among the last W views: a view whose
best node had P(same place) >= p, on the same part of the map, which carried forward by the
moves the agent made since (forward ``step_m``, turns ``turn_deg``, nothing for a blocked move:
what its bumper tells it) lands within ``tol`` m of the firing view's best node on the map.
A look-alike seen once is not confirmed by where the agent was before. With ``--fuse`` the
homing starts from the mean of the confirming fixes' carried poses and the view's node, not
from the node alone. With ``--carry`` a second way in: arrival also fires where the newest fix of
the last W views, carried forward, lands within r of the goal's place (the view's goal score
still >= q), homing from that carried pose: the passes, where the robot crossed the region
without a sure match there.

The views are re-rendered as in map_arrive.py (its ``views``), so W = 0 is round 9's arrival
and must reproduce map_arrive.py's figure for the same r, p, q (a positive control). The
agent's moves are read off the logged trajectory (each step either moves ``step_m`` ahead,
turns ``turn_deg`` or, blocked, nothing: the room is kinematic), and the carried poses are
integrated from those nominal moves; the probe prints the largest gap between them and the
true relative poses (a second control: about 1e-4 m, the logged poses being rounded to 0.1 mm).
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
from vaimitate.navigate.map_home import (
    FORWARD,
    LEFT,
    RIGHT,
    carry,
    dead_reckon,
    goal_place,
    homing_moves,
    mean_pose,
)
from vaimitate.navigate.trials import wilson
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from common import in_frame, nav_run, stop_run_parser  # noqa: E402
from map_arrive import map_agent, views  # noqa: E402
from map_home import home  # noqa: E402

LOOKALIKE_M = 0.5
"""a firing view's best node recorded further than this from the robot is a look-alike"""


def moves_odometry(traj: np.ndarray, step_m: float, turn_deg: float) -> np.ndarray:
    """traj: (V, 3) logged poses -> (V, 3) the agent's dead reckoning from its first view
    (map_home.dead_reckon, as the agent runs it), the moves read off the trajectory: ahead,
    a turn, or a blocked move (the bumper)."""
    turn = math.radians(turn_deg)
    out = np.zeros((len(traj), 3))
    for t in range(1, len(traj)):
        d_yaw = (traj[t, 2] - traj[t - 1, 2] + math.pi) % (2 * math.pi) - math.pi
        moved = math.hypot(*(traj[t, :2] - traj[t - 1, :2])) > step_m / 2
        action = LEFT if d_yaw > turn / 2 else RIGHT if d_yaw < -turn / 2 else FORWARD
        out[t] = dead_reckon(out[t - 1], action, action == FORWARD and not moved, step_m, turn_deg)
    return out


def fixes(rows: np.ndarray, odo: np.ndarray, pose: np.ndarray, w: int, p: float, t: int):
    """The fixes of views t-w .. t-1 (best node with P >= p), newest first, each as (its node,
    its map pose carried forward to view t)."""
    for s in range(t - 1, max(0, t - w) - 1, -1):
        if rows[s, 1] >= p:
            fix = int(rows[s, 0])
            yield fix, carry(pose[fix], odo[s], odo[t])


def confirmations(
    rows: np.ndarray,
    odo: np.ndarray,
    pose: np.ndarray,
    part: np.ndarray,
    w: int,
    p: float,
    tol: float,
) -> list[list[np.ndarray]]:
    """Per view t: the carried map poses of the confirming fixes (``fixes`` on t's part of the
    map, carried within ``tol`` of t's best node), as the agent's ``_confirming`` finds them."""
    out = []
    for t in range(len(rows)):
        node = int(rows[t, 0])
        out.append(
            [
                at
                for fix, at in fixes(rows, odo, pose, w, p, t)
                if part[fix] == part[node] and math.hypot(*(at[:2] - pose[node, :2])) <= tol
            ]
        )
    return out


def carried_arrivals(
    rows: np.ndarray,
    odo: np.ndarray,
    pose: np.ndarray,
    part: np.ndarray,
    goal: np.ndarray,
    goal_part: int,
    w: int,
    p: float,
    q: float,
    r: float,
) -> list[np.ndarray | None]:
    """Per view t (``--carry``): the newest fix of the last w views carried forward, where it
    lands within r of the goal's place (on its part) and the view's goal score is >= q."""
    out: list[np.ndarray | None] = []
    for t in range(len(rows)):
        newest = next(fixes(rows, odo, pose, w, p, t), None)
        hit = None
        if newest is not None and rows[t, 2] >= q and part[newest[0]] == goal_part:
            at = newest[1]
            hit = at if math.hypot(*(at[:2] - goal[:2])) <= r else None
        out.append(hit)
    return out


def main() -> None:
    ap = stop_run_parser(__doc__)
    ap.add_argument("--r", type=float, default=0.5, help="nav.arrive_m")
    ap.add_argument("--p", type=float, default=0.5, help="nav.arrive_p (and the fixes' floor)")
    ap.add_argument("--q", type=float, default=0.1, help="nav.arrive_goal_p")
    ap.add_argument("--window", type=int, nargs="+", default=[0, 3, 5, 10, 20])
    ap.add_argument("--tol", type=float, nargs="+", default=[0.2, 0.3, 0.5])
    ap.add_argument("--fuse", action="store_true", help="also score homing from the fused pose")
    ap.add_argument(
        "--carry",
        action="store_true",
        help="also arrive where the newest fix, carried forward, lands near the goal's place",
    )
    args = ap.parse_args()
    system, cfg, agent = map_agent(args.checkpoint, args.run)
    pose, part = agent.map_pose, agent.map_part
    truth = np.asarray(load_catalog(agent.memory.source).pose)  # the report's only use
    eps, goals_pose, trials = nav_run(args.run, args.episodes)
    ecfg = EvalConfig()
    data, gap = [], 0.0
    with world_from_description(system.env) as world:
        for trial in trials:
            ep = eps[trial["episode"]]
            goal_view = world.camera.render(*ep.goal)
            g = goal_view if agent.reads_rgb else to_model_view(goal_view[None])[0]
            rows = views(agent, world, trial, g)
            traj = np.asarray(trial["trajectory"], np.float64)[: len(rows)]
            odo = moves_odometry(traj, agent.step_m, agent.turn_deg)
            rel_true = in_frame(traj, traj[0])
            if len(traj) > 1:
                gap = max(gap, float(np.abs(odo[:, :2] - rel_true[:, :2]).max()))
            data.append((rows, odo, traj))

        def outcome(trial: dict, t: int, est: np.ndarray) -> tuple[bool, float]:
            """Home in the room from view t, starting from the map estimate ``est``."""
            gn = [x["node"] for x in trial["diagnosis"]["goal_nodes"]]
            goal = goal_place(pose, part, gn)
            moves = homing_moves(est, goal, agent.step_m, agent.turn_deg, cfg.map_home_tol)
            world.robot.set_pose(*trial["trajectory"][t])
            taken = home(world, moves)
            m, deg = pose_error(np.asarray([world.pose]), goals_pose[trial["episode"]])
            ok = (
                m[0] <= ecfg.success_m and deg[0] <= ecfg.success_deg and t + taken < ecfg.max_steps
            )
            return bool(ok), float(m[0])

        print(
            f"{args.run}: {len(trials)} trials, {sum(t['success'] for t in trials)} successes; "
            f"dead reckoning against the true relative poses: at most {gap:.2e} m"
        )
        print(f"arrival r {args.r} p {args.p} q {args.q}")
        print(
            f"{'variant':<30} successes [95 % CI]  fired saved spoiled  (vs round 9: "
            "+ -)  failed: look-alike / not"
        )
        variants = [("none", 0, 0.0, False)]
        for w, tol, fuse in itertools.product(args.window, args.tol, [False, True]):
            if w > 0 and (fuse <= args.fuse):
                variants.append(("confirm", w, tol, fuse))
        for w in args.window if args.carry else []:
            if w > 0:
                variants.append(("carry", w, 0.0, False))
        base: list[bool] = []  # round 9's arrival, trial by trial (the first variant)
        for kind, w, tol, fuse in variants:
            wins = fired = saved = spoiled = alike = other = 0
            ends: list[bool] = []
            for trial, (rows, odo, traj) in zip(trials, data, strict=True):
                ok = (rows[:, 1] >= args.p) & (rows[:, 2] >= args.q) & (rows[:, 3] <= args.r)
                conf = (
                    confirmations(rows, odo, pose, part, w, args.p, tol)
                    if kind == "confirm"
                    else None
                )
                if kind == "carry":
                    gn = [x["node"] for x in trial["diagnosis"]["goal_nodes"]]
                    goal = goal_place(pose, part, gn)
                    far = carried_arrivals(
                        rows, odo, pose, part, goal, part[gn[0]], w, args.p, args.q, args.r
                    )
                else:
                    far = [None] * len(rows)
                t = next(
                    (
                        t
                        for t in range(len(rows))
                        if (ok[t] and (conf is None or conf[t])) or far[t] is not None
                    ),
                    None,
                )
                was = bool(trial["success"])
                if t is None:
                    now = was
                else:
                    node = int(rows[t, 0])
                    if ok[t] and (conf is None or conf[t]):
                        est, at = pose[node], truth[node]
                        if fuse:
                            est = mean_pose([est, *conf[t]])
                    else:  # arrived by the carried fix alone
                        est, at = far[t], None
                    now, _ = outcome(trial, t, est)
                    fired += 1
                    if not now and at is not None:
                        off, _ = pose_error(at, traj[t])
                        alike += off > LOOKALIKE_M
                        other += off <= LOOKALIKE_M
                wins += now
                saved += now and not was
                spoiled += was and not now
                ends.append(bool(now))
            base = base or ends
            gained = sum(e and not b for e, b in zip(ends, base, strict=True))
            lost = sum(b and not e for e, b in zip(ends, base, strict=True))
            lo, hi = wilson(wins, len(trials))
            name = {
                "none": "round 9 (no window)",
                "confirm": f"confirm W {w} tol {tol}{' fused' if fuse else ''}",
                "carry": f"carry W {w}",
            }[kind]
            print(
                f"{name:<30} {wins:4d} [{lo:.2f}, {hi:.2f}]  {fired:5d} {saved:5d} {spoiled:7d}"
                f"  {gained:4d} {lost:4d}  {alike:8d} / {other}"
            )


if __name__ == "__main__":
    main()
