"""Probe: would a short climb on the goal score, run where the stop fires, save early stops?

    .venv/bin/python scripts/probes/stop_approach.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/px-dev7/closures_per_frame_3

On dev (the three seeds' runs with ``nav.closures_per_frame=3``), 26 of 39 failures are early
stops: 4 within 0.5 m of the goal but more than 45° off its heading (the right place, the wrong
way), 14 at 0.5–1 m, 8 farther. The head's score peaks inside the region in all but 2 of the
reached trials (round 4), so instead of stopping where it first passes ``stop_p``, the agent
could climb it:

- ``turn``: turn left once; while the score rises keep turning that way, and at the first fall
  turn back one. If the first turn did not raise it by ``margin``, try right the same way
  (two turns), and if that fails too, turn back to the start. Turns are exact, so the climb
  ends on the best heading it saw.
- ``forward``: step forward while the score rises by ``margin``; a forward step cannot be
  undone cheaply, so it ends one step past the peak (or where a step was blocked).
- ``turn+forward``: both, in that order.

For every trial of a nav run that stopped, the robot is put at its stop pose in the real room
and each climb is stepped there (pybullet, collisions included), each view scored against the
goal view by the checkpoint's head, P(same place) (what the agent's stop reads). A climb is
scored at the pose it ends on. Positive controls: the view at the stop pose reproduces the
trace's last score; the rule "stop where you are" reproduces the run's successes. It counts
saved (early stop -> success) and spoiled (success -> failure) trials and the extra actions.
Pose truth puts the robot there and labels the end; the climbs read views only.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from vaimitate.config import EvalConfig
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.reach_stage import view_features
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from common import nav_run, stop_run_parser  # noqa: E402  scripts/probes/common.py

FORWARD, RIGHT, LEFT = 0, 1, 2
MAX_TURNS = 6
"""turns each way a climb may take"""


class Probe:
    """The robot at a pose in the room, its view scored against one goal."""

    def __init__(self, world, system, heads, goal_u: np.ndarray):
        self.world, self.system, self.heads, self.goal_u = world, system, heads, goal_u
        self.actions = 0

    def score(self) -> float:
        view = to_model_view(self.world.render()[None])
        u = view_features(self.system, self.heads, view)
        with torch.no_grad():
            p = self.heads.reach(torch.from_numpy(u), torch.from_numpy(self.goal_u[None]))
        return float(p.softmax(-1)[0, 0])

    def step(self, action: int) -> bool:
        """True if blocked."""
        self.actions += 1
        return self.world.step(action)


def climb_turn(pr: Probe, s0: float, margin: float) -> float:
    """Turn to the best-scored heading nearby (see the module docstring); the final score."""
    for first, back in ((LEFT, RIGHT), (RIGHT, LEFT)):
        if first == RIGHT:  # from one left of the start: two right turns
            pr.step(RIGHT)
        if pr.step(first):
            continue
        s = pr.score()
        if s < s0 + margin:
            if first == LEFT:
                continue
            pr.step(LEFT)  # back to the start
            return s0
        for _ in range(MAX_TURNS - 1):
            if pr.step(first):
                return s
            nxt = pr.score()
            if nxt <= s:
                pr.step(back)
                return s
            s = nxt
        return s
    return s0


def climb_forward(pr: Probe, s0: float, margin: float, most: int = 8) -> float:
    s = s0
    for _ in range(most):
        if pr.step(FORWARD):
            return s
        nxt = pr.score()
        if nxt < s + margin:
            return nxt
        s = nxt
    return s


RULES: dict[str, Callable[[Probe, float, float], float]] = {
    "stay": lambda pr, s, m: s,
    "turn": climb_turn,
    "forward": climb_forward,
    "turn+forward": lambda pr, s, m: climb_forward(pr, climb_turn(pr, s, m), m),
}


def main() -> None:
    ap = stop_run_parser(__doc__)
    ap.add_argument("--margin", type=float, nargs="+", default=[0.0, 0.05, 0.1])
    args = ap.parse_args()
    system = load_system(args.checkpoint)
    heads = system.reach_heads
    eps, goals_pose, trials = nav_run(args.run, args.episodes)
    cfg = EvalConfig()
    stopped = [t for t in trials if t["stopped"]]
    results: dict[tuple[str, float], list[tuple[bool, bool, int]]] = {}
    ctl = []
    with world_from_description(system.env) as world:
        goal_u = {}
        for name, ep in eps.items():
            g = to_model_view(world.camera.render(*ep.goal)[None])
            goal_u[name] = view_features(system, heads, g)[0]
        for t in stopped:
            start = t["trajectory"][-1]
            goal = goals_pose[t["episode"]]
            was = bool(t["success"])
            for name, margin in [("stay", 0.0)] + [
                (r, m) for r in RULES if r != "stay" for m in args.margin
            ]:
                world.robot.set_pose(*start)
                pr = Probe(world, system, heads, goal_u[t["episode"]])
                s0 = pr.score()
                if name == "stay":
                    ctl.append(abs(s0 - t["diagnosis"]["goal_p"][-1][0]))
                RULES[name](pr, s0, margin)
                m, deg = pose_error(np.asarray([world.pose], np.float64), goal)
                ok = bool(m[0] <= cfg.success_m and deg[0] <= cfg.success_deg)
                over = t["steps"] + pr.actions > cfg.max_steps
                results.setdefault((name, margin), []).append((was, ok and not over, pr.actions))
    print(
        f"{len(stopped)} stopped trials of {len(trials)}, {sum(t['success'] for t in stopped)} "
        f"successes; positive control |P(stop view) - trace| median {np.median(ctl):.4f}, "
        f"max {max(ctl):.4f}"
    )
    print("rule           margin  successes  saved  spoiled  extra actions (mean)")
    for (name, margin), rows in results.items():
        r = np.array(rows, dtype=float)
        print(
            f"{name:14s} {margin:6.2f} {int(r[:, 1].sum()):10d} "
            f"{int(((r[:, 1] == 1) & (r[:, 0] == 0)).sum()):6d} "
            f"{int(((r[:, 1] == 0) & (r[:, 0] == 1)).sum()):8d} {r[:, 2].mean():21.2f}"
        )


if __name__ == "__main__":
    main()
