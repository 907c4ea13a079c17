"""Propose goal-finding episodes for a room: random free goal poses, and starts 20-40 actions
away whose view shares no landmark with the goal's. Prints YAML for configs/evaluate/episodes/.

    .venv/bin/python scripts/find_episodes.py --room default --n 4 --seed 0
    # dev.yaml: 10 episodes, none within 0.5 m of a canonical start or goal
    .venv/bin/python scripts/find_episodes.py --n 10 --seed 11 --avoid default
    # dev2.yaml: 13 more, none within 0.5 m of a canonical or extended start or goal
    .venv/bin/python scripts/find_episodes.py --n 20 --seed 23 --avoid default --avoid extended \
        --min-separation 1.0
    # dev3.yaml (round 15): 12 more, 0.5 m from every reported start or goal, 0.3 m from the
    # tuning files' (the room has no room left for 0.5 m from all four files)
    .venv/bin/python scripts/find_episodes.py --n 12 --seed 41 --avoid default --avoid extended \
        --avoid-loose dev --avoid-loose dev2 --min-separation 1.0
    # holdout.yaml (round 20): 16 more, never tuned on; 0.5 m from the reported files' starts
    # and goals, 0.15 m from the tuning files'
    .venv/bin/python scripts/find_episodes.py --n 16 --seed 97 --avoid default --avoid extended \
        --avoid-loose dev --avoid-loose dev2 --avoid-loose dev3 --avoid-loose-m 0.15 \
        --min-separation 0.5
    # dev-walls.yaml (round 21): a tuning file of goals within 0.5 m of a wall, where the
    # room's textures repeat and most of the stack's failures fall; 0.5 m from the reported
    # files' starts and goals, 0.15 m from the tuning and held-out files'
    .venv/bin/python scripts/find_episodes.py --n 12 --seed 131 --goal-wall 0.5 --avoid default \
        --avoid extended --avoid-loose dev --avoid-loose dev2 --avoid-loose dev3 \
        --avoid-loose holdout --avoid-loose-m 0.15 --min-separation 0.5
    # near.yaml: 5-15 actions, the goal may be in view
    .venv/bin/python scripts/find_episodes.py --n 10 --seed 5 --min-path 5 --max-path 15 \
        --overlap allow --distance 0.3 1.2 --facing any
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from vaimitate.config import EnvConfig, EvalConfig
from vaimitate.navigate.episodes import Episode, EpisodeError, check_episode, load_episodes
from vaimitate.sim.world import World


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--room", default="default")
    ap.add_argument("--n", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--min-separation",
        type=float,
        default=1.5,
        help="metres between the chosen episodes' starts, and between their goals",
    )
    ap.add_argument("--min-path", type=int, default=EvalConfig.min_path)
    ap.add_argument("--max-path", type=int, default=EvalConfig.max_path)
    ap.add_argument("--overlap", choices=("forbid", "allow"), default="forbid")
    ap.add_argument("--tries", type=int, default=5000, help="candidate episodes to draw")
    ap.add_argument(
        "--goal-wall", type=float, default=0.0, help="goals within this many metres of a wall"
    )
    ap.add_argument("--distance", type=float, nargs=2, default=(1.0, 2.5), help="start-goal m")
    ap.add_argument(
        "--facing", choices=("away", "any"), default="away", help="start heading vs the goal"
    )
    for flag, metres, why in (
        ("--avoid", 0.5, ""),
        ("--avoid-loose", 0.3, ": the tuning files, once the room is too full for 0.5 m"),
    ):  # a file's starts and goals, and how near a new start or goal may come to them
        what = f"episodes file no new start or goal may come within {flag}-m of (repeatable)"
        ap.add_argument(flag, action="append", default=[], help=what + why)
        ap.add_argument(f"{flag}-m", type=float, default=metres)
    args = ap.parse_args()
    cfg = dataclasses.replace(
        EvalConfig(), min_path=args.min_path, max_path=args.max_path, overlap=args.overlap
    )
    taken = [  # (x, y, how near a new start or goal may come)
        (*p[:2], m)
        for names, m in ((args.avoid, args.avoid_m), (args.avoid_loose, args.avoid_loose_m))
        for name in names
        for e in load_episodes(name)[1]
        for p in (e.start, e.goal)
    ]
    rng = np.random.default_rng(args.seed)
    found: list[Episode] = []
    with World(EnvConfig(room=args.room)) as world:
        tries, hx, hy = 0, *world.room.half
        while len(found) < args.n and tries < args.tries:
            goal = world.random_free_pose(rng)
            if args.goal_wall > 0 and min(hx - abs(goal[0]), hy - abs(goal[1])) > args.goal_wall:
                continue  # not a try: about one free pose in seven is this near a wall
            tries += 1
            d = rng.uniform(*args.distance)
            ang = rng.uniform(-math.pi, math.pi)
            sx, sy = goal[0] + d * math.cos(ang), goal[1] + d * math.sin(ang)
            # face away from the goal, give or take 60 degrees: the goal is out of view
            syaw = math.atan2(sy - goal[1], sx - goal[0]) + rng.uniform(-1.0, 1.0)
            if args.facing == "any":
                syaw = rng.uniform(-math.pi, math.pi)
            if not world.is_free(sx, sy, syaw):
                continue
            if any(
                math.hypot(px - qx, py - qy) < m
                for px, py in ((sx, sy), goal[:2])
                for qx, qy, m in taken
            ):
                continue
            if any(
                math.hypot(sx - e.start[0], sy - e.start[1]) < args.min_separation
                or math.hypot(goal[0] - e.goal[0], goal[1] - e.goal[1]) < args.min_separation
                for e in found
            ):
                continue
            ep = Episode(chr(ord("A") + len(found)), (sx, sy, syaw), goal)
            try:
                found.append(check_episode(world, ep, cfg))
            except EpisodeError:
                continue
    print(f"room: {args.room}\nepisodes:")
    for ep in found:
        s = [round(ep.start[0], 2), round(ep.start[1], 2), round(math.degrees(ep.start[2]), 1)]
        g = [round(ep.goal[0], 2), round(ep.goal[1], 2), round(math.degrees(ep.goal[2]), 1)]
        print(f"  - {{name: {ep.name}, start: {s}, goal: {g}}}  # {ep.path} actions")


if __name__ == "__main__":
    main()
