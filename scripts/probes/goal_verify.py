"""Goal-verification probe: could the robot tell the goal's place from a look-alike by going
there and looking, where the exploration's frames cannot?

    .venv/bin/python scripts/probes/goal_verify.py runs/px-ours-s0/checkpoints/last.ckpt \
        --n 500 --seed 0 > results/probes/goal-verify-s0.txt
    .venv/bin/python scripts/probes/goal_verify.py runs/px-ours-s0/checkpoints/last.ckpt \
        --n 300 --seed 1 --at-frames      # the positive control

The exploration turned in 15° steps from one start, so its frames face a fixed grid of
headings, and a goal between two of them is seen from its own place only up to 7.5° off, while
a look-alike elsewhere may be seen at the goal's exact heading. The robot at test time turns
on its own grid (its start heading), so a view it takes at the goal's place can match the goal
better than any recorded frame. This probe asks whether that information is there before any
agent is built. For each random goal (free poses none within 0.5 m of a reported start or
goal), the goal's nodes (navigate/goal.py) are grouped into *places* on the metric map (a node
more than ``--place-m`` from every earlier place's first node starts a new one), and where
there are two or more (the ambiguous goals), the robot's arrival at each place is simulated:
the place's map position taken into the room by a rigid fit of the map part to its frames'
recorded poses (diagnosis only, standing in for the drive's homing), the heading the place's
first node's, on a robot grid offset from it by a random δ in ±7.5°, and views rendered there
at δ + k·15°, k in -1..1 (a turn either way). Each place is scored by the best of its views:
the head's P(same place | view, goal) (``head``), or the SeqSLAM-style pixel distance of
scripts/probes/goal_pixels.py (``pixels``). Reported over the ambiguous goals: how often the
place each rule picks is within ``success_m`` of the goal, against the default's goal place
(the median of the nodes, as the agent homes), the first node's place, the mean of the first
place's nodes, and the hedge (``nav.goal_place=centre``, 0.8 m; round 21). Positive control
(``--at-frames``): goals at recorded poses, where the first node's place should be right.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig, NavConfig
from vaimitate.learn.odometry import env_steps
from vaimitate.navigate.goal import attach_goal
from vaimitate.navigate.map_home import goal_place
from vaimitate.navigate.trials import wilson
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from goal_nodes import draw_goals, goal_kind, goal_parser, goal_view, probe_agent  # noqa: E402
from goal_pixels import patch_normalise, pixel_distance  # noqa: E402
from goal_place import map_fits  # noqa: E402


def places(pose: np.ndarray, nodes: np.ndarray, place_m: float) -> list[list[int]]:
    """nodes: (K,) best first, on one map part -> groups of them, each led by its best node."""
    out: list[list[int]] = []
    for n in nodes:
        for group in out:
            if math.hypot(*(pose[n, :2] - pose[group[0], :2])) <= place_m:
                group.append(int(n))
                break
        else:
            out.append([int(n)])
    return out


def main() -> None:
    ap = goal_parser(__doc__)
    ap.add_argument("--place-m", type=float, default=0.3)
    args = ap.parse_args()
    cfg, ecfg = NavConfig(), EvalConfig()
    system, agent, _, _, truth = probe_agent(args.checkpoint, cfg)
    sc, u = agent.scorer, agent.u
    pose, part = agent.map_pose, agent.map_part
    fits = map_fits(pose, part, truth)
    rng = np.random.default_rng([args.seed, 0x5EE])
    turn = math.radians(env_steps(system.env)[1])
    rules = ("default place", "first node's place", "first place's mean", "hedge", "head", "pixels")
    hits = dict.fromkeys(rules, 0)
    ambiguous = unambiguous = 0
    with world_from_description(system.env) as world:
        for goal in draw_goals(world, args, truth):
            g = np.asarray(goal, np.float64)
            ug = goal_view(agent, world, goal)
            grey_goal = patch_normalise(to_model_view(world.camera.render(*goal)[None])[0])
            nodes = np.asarray(attach_goal(sc, u, agent.memory, ug, cfg))
            nodes = nodes[part[nodes] == part[nodes[0]]]
            if part[nodes[0]] not in fits:
                continue
            groups = places(pose, nodes, args.place_m)
            if len(groups) < 2:
                unambiguous += 1
                continue
            ambiguous += 1
            r, me, mt = fits[part[nodes[0]]]
            spin = math.atan2(r[1, 0], r[0, 0])  # the map's rotation into the room

            def room(xy: np.ndarray, r=r, me=me, mt=mt) -> np.ndarray:
                return r @ (xy - me) + mt

            def inside(xy: np.ndarray, g: np.ndarray = g) -> bool:
                return bool(math.hypot(*(xy - g[:2])) <= ecfg.success_m)

            hits["default place"] += inside(room(goal_place(pose, part, list(nodes))[:2]))
            hits["first node's place"] += inside(room(pose[groups[0][0], :2]))
            hits["first place's mean"] += inside(room(pose[groups[0], :2].mean(0)))
            hedge = goal_place(pose, part, list(nodes), 0.8, "centre")[:2]
            hits["hedge"] += inside(room(hedge))
            delta = rng.uniform(-turn / 2, turn / 2)
            best = {"head": (-np.inf, None), "pixels": (np.inf, None)}
            for group in groups:
                xy = room(pose[group, :2].mean(0))
                yaw = pose[group[0], 2] + spin + delta
                views = [world.camera.render(xy[0], xy[1], yaw + k * turn) for k in (-1, 0, 1)]
                grey = to_model_view(np.stack(views))
                feats = np.stack([agent._unit(v if agent.reads_rgb else q)
                                  for v, q in zip(views, grey, strict=True)])  # fmt: skip
                p_same = float(sc.near(feats, np.repeat(ug[None], 3, 0)).max())
                pix = float(pixel_distance(grey_goal, patch_normalise(grey), 4).min())
                if p_same > best["head"][0]:
                    best["head"] = (p_same, xy)
                if pix < best["pixels"][0]:
                    best["pixels"] = (pix, xy)
            for key, (_, xy) in best.items():
                hits[key] += inside(xy)
    kind = goal_kind(args)
    print(f"{args.checkpoint}: {args.n} goals at {kind}, seed {args.seed}; places "
          f"{args.place_m} m apart: {ambiguous} goals with two or more, "
          f"{unambiguous} with one")  # fmt: skip
    print(f"{'the place picked by':<22} {'within the region':>24}   (of the ambiguous goals)")
    for key, c in hits.items():
        lo, hi = wilson(c, ambiguous) if ambiguous else (0.0, 0.0)
        print(f"{key:<22} {c:5d}/{ambiguous} [{lo:.2f}, {hi:.2f}]")


if __name__ == "__main__":
    main()
