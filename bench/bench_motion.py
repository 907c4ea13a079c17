"""The test world's motion (``evaluate --set motion=dynamic``): the wheeled body's cost per
move, and per trial step with the camera, against the kinematic body.

    python bench/bench_motion.py --moves 300

Both worlds walk the same seeded random actions from the same random free pose (a blocked
move restarts the walk at the next of a seeded list of free poses, as
scripts/probes/motion_error.py does); the wheeled body's moves are not exact, so the two
paths part after the first move and their blocked counts (the last timed walk's) differ.
"Per move" times ``World.step`` alone; "per step" adds the camera's render, which a trial
pays every step too, so it is the ratio a user sees in an evaluation's simulator time. Each is
timed twice in the order ABBA (a drift in the machine's speed cancels). The bare path is the
kinematic body.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from vaimitate.config import EnvConfig
from vaimitate.sim.world import World


def _walk(world: World, moves: int, render: bool) -> tuple[float, int]:
    """(seconds, blocked moves) of ``moves`` seeded random moves."""
    rng = np.random.default_rng(0)
    world.robot.set_pose(*world.random_free_pose(rng))
    actions = rng.integers(0, 3, moves)
    restarts = [world.random_free_pose(rng) for _ in range(moves)]  # drawn before timing
    blocked = 0
    start = time.perf_counter()
    for a, pose in zip(actions, restarts, strict=True):
        if world.step(int(a)):
            blocked += 1
            world.robot.set_pose(*pose)
        if render:
            world.camera.render(*world.pose)
    return time.perf_counter() - start, blocked


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moves", type=int, default=300)
    args = ap.parse_args(argv)
    res: dict = {"moves": args.moves}
    with World(EnvConfig()) as kin, World(EnvConfig(motion="dynamic")) as dyn:
        for render, key in ((False, "move"), (True, "step")):
            _walk(kin, 5, render), _walk(dyn, 5, render)  # warm both
            times: dict[str, list[float]] = {"kinematic": [], "dynamic": []}
            for name, world in (("kinematic", kin), ("dynamic", dyn), ("dynamic", dyn),
                                ("kinematic", kin)):  # fmt: skip
                took, blocked = _walk(world, args.moves, render)
                times[name].append(took)
                res[f"{name}_blocked"] = blocked
            for name, t in times.items():
                res[f"{name}_ms_per_{key}"] = round(1000 * float(np.mean(t)) / args.moves, 3)
            res[f"ratio_{key}_dynamic_vs_kinematic"] = round(
                res[f"dynamic_ms_per_{key}"] / max(res[f"kinematic_ms_per_{key}"], 1e-9), 2
            )
    print(json.dumps(res, indent=1))
    print(f"per move: ratio dynamic/kinematic {res['ratio_move_dynamic_vs_kinematic']}")
    step = res["ratio_step_dynamic_vs_kinematic"]
    print(f"per step (move + render): ratio dynamic/kinematic {step}")
    return res


if __name__ == "__main__":
    main()
