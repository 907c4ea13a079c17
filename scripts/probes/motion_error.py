"""How far the wheeled body's moves are from the nominal ones, and whether it hits what the
kinematic body hits (``evaluate --set motion=dynamic``).

    .venv/bin/python scripts/probes/motion_error.py --moves 600 --poses 400 \
        > results/probes/motion_error.txt

Part 1: a random walk of ``--moves`` actions in the dynamic world (restarted at a random free
pose after a blocked move); each unblocked forward step's length along the heading, each
turn's angle, and how far a turn moved the centre. Part 2: from ``--poses`` random free poses,
each of the three moves in both worlds, counted by whether each was blocked. Positive control:
the kinematic world on the same walk, whose steps, turns and drift must be exactly nominal.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from vaimitate.config import EnvConfig
from vaimitate.sim.robot import wrap
from vaimitate.sim.world import World

LEFT = 2


def walk(world: World, moves: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(steps m, turns degrees, turns' centre drift m) of a seeded random walk."""
    rng = np.random.default_rng(seed)
    world.robot.set_pose(*world.random_free_pose(rng))
    steps, turns, drift = [], [], []
    for _ in range(moves):
        a = int(rng.integers(0, 3))
        x, y, yaw = world.pose
        if world.step(a):
            world.robot.set_pose(*world.random_free_pose(rng))
            continue
        x2, y2, yaw2 = world.pose
        if a == 0:
            steps.append((x2 - x) * math.cos(yaw) + (y2 - y) * math.sin(yaw))
        else:
            turns.append(math.degrees(wrap(yaw2 - yaw)) * (1 if a == LEFT else -1))
            drift.append(math.hypot(x2 - x, y2 - y))
    return np.asarray(steps), np.asarray(turns), np.asarray(drift)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moves", type=int, default=600)
    ap.add_argument("--poses", type=int, default=400)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    env = EnvConfig()
    print(f"nominal: step {env.forward_step_m} m, turn {env.turn_step_deg} degrees")
    for motion in ("kinematic", "dynamic"):  # kinematic first: the positive control
        with World(EnvConfig(motion=motion)) as w:
            steps, turns, drift = walk(w, args.moves, args.seed)
        print(
            f"{motion}: {len(steps)} steps {steps.mean():.4f} m (std {steps.std():.4f}, "
            f"{steps.mean() / env.forward_step_m - 1:+.1%}); {len(turns)} turns "
            f"{turns.mean():.2f} degrees (std {turns.std():.2f}, "
            f"{turns.mean() / env.turn_step_deg - 1:+.1%}); a turn's centre drift "
            f"{drift.mean() * 1000:.1f} mm"
        )
    rng = np.random.default_rng(args.seed + 1)
    table = np.zeros((3, 2, 2), int)  # action, kinematic blocked, dynamic blocked
    with World(EnvConfig()) as kin, World(EnvConfig(motion="dynamic")) as dyn:
        for _ in range(args.poses):
            pose = kin.random_free_pose(rng)
            for a in range(3):
                kin.robot.set_pose(*pose)
                dyn.robot.set_pose(*pose)
                table[a, int(kin.step(a)), int(dyn.step(a))] += 1
    for a, name in enumerate(("forward", "right", "left")):
        t = table[a]
        print(
            f"{name}: both free {t[0, 0]}, both blocked {t[1, 1]}, only dynamic blocked "
            f"{t[0, 1]}, only kinematic blocked {t[1, 0]}"
        )
    agree = int(table[:, 0, 0].sum() + table[:, 1, 1].sum())
    print(f"the two bodies block the same moves in {agree} of {table.sum()} (pose, move) pairs")


if __name__ == "__main__":
    main()
