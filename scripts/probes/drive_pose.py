"""How far the map drive's pose estimate is from the robot's true pose (``execute=map``).

Usage: ``python scripts/probes/drive_pose.py CHECKPOINT --episodes dev --trials 1 [--set
nav.KEY=V ...]``. Runs the trials as `evaluate` does (same seeds) and, at each view, reads the
agent's map pose estimate (``MapNavAgent.est``) and the simulator's true pose (diagnosis only:
the agent never reads it). The map is aligned rigidly to the recorded poses of its part's
frames (Procrustes, goal_place.py's ``align``). Prints the estimate's position and heading
error by quantile, the share of views the drive acted at, and per trial the outcome.
Positive control: the same errors for the view's best node alone, which the estimate should
beat (it votes over ``drive_window`` of them).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from vaimitate.config import ConfigError, EvalConfig, NavConfig, load
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate.episodes import load_episodes
from vaimitate.navigate.nav_build import data_folder, make_nav_agent
from vaimitate.navigate.trials import run_trial
from vaimitate.sim.robot import wrap
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from goal_place import align  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--episodes", default="dev")
    ap.add_argument("--trials", type=int, default=1)
    ap.add_argument("--set", nargs="*", default=[], help="nav.KEY=V overrides")
    ap.add_argument("--only", nargs="*", default=[], help="these episodes only, view by view")
    args = ap.parse_args()
    # the CLI's parser and checks (a bad key or value is a one-line ConfigError)
    keys = ["execute=map", *(k.removeprefix("nav.") for k in args.set)]
    try:
        cfg = load(NavConfig, overrides=keys)
    except ConfigError as e:
        ap.error(str(e))
    system = load_system(args.checkpoint)
    agent = make_nav_agent(system, args.checkpoint, cfg)
    pose, part = agent.map_pose, agent.map_part
    truth = np.asarray(load_catalog(data_folder(args.checkpoint, cfg)).pose, np.float64)
    big = np.bincount(part).argmax()
    on = np.flatnonzero(part == big)
    r, me, mt = align(pose[on, :2], truth[on, :2])
    rot = math.atan2(r[1, 0], r[0, 0])

    def to_world(p: np.ndarray) -> np.ndarray:
        return np.r_[(p[:2] - me) @ r.T + mt, p[2] + rot]

    def error(p: np.ndarray, true: tuple[float, float, float]) -> tuple[float, float]:
        w = to_world(p)
        return math.hypot(w[0] - true[0], w[1] - true[1]), abs(math.degrees(wrap(w[2] - true[2])))

    est_err, node_err, drove, views = [], [], 0, 0
    ecfg = EvalConfig(episodes=args.episodes)
    _, episodes = load_episodes(args.episodes)
    act = agent.act
    with world_from_description(system.env) as world:

        def watched(obs: np.ndarray) -> int:
            true = world.pose
            a = act(obs)
            if agent.est is not None and agent.part == big:
                est_err.append(error(agent.est, true))
            if args.only:
                e = error(agent.est, true) if agent.est is not None else (math.nan, math.nan)
                print(f"  true {np.round(true, 2)} est err {e[0]:.2f} m {e[1]:.0f} deg "
                      f"action {a} fixes {len(agent.drive.fixes)}")  # fmt: skip
            node, p = agent._best(agent._matched)
            if p >= cfg.drive_p and part[node] == big:
                node_err.append(error(pose[node], true))
            return a

        agent.act = watched
        for i, ep in enumerate(episodes):
            if args.only and ep.name not in args.only:
                continue
            for k in range(args.trials):
                t = run_trial(world, agent, ep, i, k, ecfg)
                drove += agent.drove
                views += t.steps + 1
                print(f"{ep.name} trial {k}: {t.outcome}, {t.steps} steps, final "
                      f"{t.final_m:.2f} m {t.final_deg:.0f} deg, drove {agent.drove}")  # fmt: skip
    for name, e in (("estimate", est_err), ("best node (control)", node_err)):
        e = np.asarray(e)
        qm = np.quantile(e[:, 0], [0.5, 0.75, 0.9])
        qd = np.quantile(e[:, 1], [0.5, 0.75, 0.9])
        print(f"{name}: {len(e)} views, position m median/p75/p90 {qm.round(3)}, "
              f"heading deg {qd.round(1)}")  # fmt: skip
    print(f"the drive acted at {drove} of {views} views ({drove / max(views, 1):.2f})")


if __name__ == "__main__":
    main()
