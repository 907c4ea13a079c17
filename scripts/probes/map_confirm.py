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
from the node alone.

The views are re-rendered as in map_arrive.py (its ``views``), so W = 0 is round 9's arrival
and must reproduce map_arrive.py's figure for the same r, p, q (a positive control). The
agent's moves are read off the logged trajectory (each step either moves ``step_m`` ahead,
turns ``turn_deg`` or, blocked, nothing: the room is kinematic), and the carried poses are
integrated from those nominal moves; the probe prints the largest gap between them and the
true relative poses (a second control: about 1e-6 m).
"""

from __future__ import annotations

import itertools
import math
import sys
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.fit import load_system
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.navigate.map_home import goal_place, homing_moves
from vaimitate.navigate.nav_build import make_nav_agent
from vaimitate.navigate.trials import wilson
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from common import in_frame, nav_run, run_nav_config, stop_run_parser  # noqa: E402
from map_arrive import views  # noqa: E402
from map_home import home  # noqa: E402

LOOKALIKE_M = 0.5
"""a firing view's best node recorded further than this from the robot is a look-alike"""


def moves_odometry(traj: np.ndarray, step_m: float, turn_deg: float) -> np.ndarray:
    """traj: (V, 3) logged poses -> (V, 3) the agent's dead reckoning from its first view, from
    the nominal size of each move it made (read off the trajectory: ahead, a turn, or blocked)."""
    turn = math.radians(turn_deg)
    out = np.zeros((len(traj), 3))
    for t in range(1, len(traj)):
        x, y, yaw = out[t - 1]
        moved = math.hypot(*(traj[t, :2] - traj[t - 1, :2])) > step_m / 2
        d_yaw = (traj[t, 2] - traj[t - 1, 2] + math.pi) % (2 * math.pi) - math.pi
        if moved:
            x, y = x + step_m * math.cos(yaw), y + step_m * math.sin(yaw)
        elif abs(d_yaw) > turn / 2:
            yaw += math.copysign(turn, d_yaw)
        out[t] = x, y, yaw
    return out


def carried(fix: np.ndarray, rel: np.ndarray) -> np.ndarray:
    """fix: (3,) a map pose, rel: (3,) a move in its frame -> (3,) the map pose it leads to."""
    c, s = math.cos(fix[2]), math.sin(fix[2])
    return np.array(
        [fix[0] + c * rel[0] - s * rel[1], fix[1] + s * rel[0] + c * rel[1], fix[2] + rel[2]]
    )


def fused(poses: list[np.ndarray]) -> np.ndarray:
    """(3,) poses -> (3,) their mean position and circular mean heading."""
    a = np.asarray(poses)
    return np.r_[a[:, :2].mean(0), math.atan2(np.sin(a[:, 2]).mean(), np.cos(a[:, 2]).mean())]


def confirmations(
    rows: np.ndarray,
    odo: np.ndarray,
    pose: np.ndarray,
    part: np.ndarray,
    w: int,
    p: float,
    tol: float,
) -> list[list[np.ndarray]]:
    """Per view t: the carried map poses of the confirming fixes among views t-w .. t-1 (a fix:
    best node with P >= p, on t's part, carried within ``tol`` of t's best node)."""
    out: list[list[np.ndarray]] = []
    for t in range(len(rows)):
        node = int(rows[t, 0])
        found = []
        for s in range(max(0, t - w), t):
            fix = int(rows[s, 0])
            if rows[s, 1] < p or part[fix] != part[node]:
                continue
            rel = in_frame(odo[t][None], odo[s])[0]
            at = carried(pose[fix], rel)
            if math.hypot(*(at[:2] - pose[node, :2])) <= tol:
                found.append(at)
        out.append(found)
    return out


def main() -> None:
    ap = stop_run_parser(__doc__)
    ap.add_argument("--r", type=float, default=0.5, help="nav.arrive_m")
    ap.add_argument("--p", type=float, default=0.5, help="nav.arrive_p (and the fixes' floor)")
    ap.add_argument("--q", type=float, default=0.1, help="nav.arrive_goal_p")
    ap.add_argument("--window", type=int, nargs="+", default=[0, 3, 5, 10, 20])
    ap.add_argument("--tol", type=float, nargs="+", default=[0.2, 0.3, 0.5])
    ap.add_argument("--fuse", action="store_true", help="also score homing from the fused pose")
    args = ap.parse_args()
    system = load_system(args.checkpoint)
    cfg = run_nav_config(args.run)
    agent = make_nav_agent(system, args.checkpoint, cfg)
    assert agent.map_pose is not None, "the run's settings build no map (nav.map_home_max=0)"
    agent._matched = None  # no trial runs: _matches searches each view afresh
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
        print(f"{'variant':<28} successes [95 % CI]  fired saved spoiled  failed: look-alike / not")
        fuses = [False, True] if args.fuse else [False]
        for w, tol, fuse in itertools.product(args.window, args.tol, fuses):
            if w == 0 and (tol != args.tol[0] or fuse):
                continue  # no window: one row, round 9's arrival
            wins = fired = saved = spoiled = alike = other = 0
            for trial, (rows, odo, traj) in zip(trials, data, strict=True):
                ok = (rows[:, 1] >= args.p) & (rows[:, 2] >= args.q) & (rows[:, 3] <= args.r)
                conf = confirmations(rows, odo, pose, part, w, args.p, tol) if w else None
                t = next((t for t in range(len(rows)) if ok[t] and (conf is None or conf[t])), None)
                was = bool(trial["success"])
                if t is None:
                    now = was
                else:
                    node = int(rows[t, 0])
                    est = pose[node]
                    if fuse:
                        est = fused([est, *conf[t]])
                    now, _ = outcome(trial, t, est)
                    fired += 1
                    if not now:
                        off, _ = pose_error(truth[node], traj[t])
                        alike += off > LOOKALIKE_M
                        other += off <= LOOKALIKE_M
                wins += now
                saved += now and not was
                spoiled += was and not now
            lo, hi = wilson(wins, len(trials))
            name = "round 9 (no window)" if w == 0 else f"W {w} tol {tol}{' fused' if fuse else ''}"
            print(
                f"{name:<28} {wins:4d} [{lo:.2f}, {hi:.2f}]  {fired:5d} {saved:5d} {spoiled:7d}"
                f"  {alike:8d} / {other}"
            )


if __name__ == "__main__":
    main()
