"""Is a goal view unique in the room? A pixel oracle over rendered views, per episode.

    .venv/bin/python scripts/probes/goal_alias.py --episodes extended \
        --runs results/nav/px-ours-s{0,1,2}-extended-r19 > results/probes/goal-alias-extended.txt

Round 21 put most of the nav stack's failures on goals whose view the room repeats (periodic
wall textures). This asks the room itself, with no learned part: for each episode's goal it
renders the view at every free pose of a lattice over the room (``--step`` apart, facing the
goal's heading: a view repeated by translation along a wall keeps its heading), keeps the
``--refine`` nearest in pixels and renders around each of them again (±``--step``/2, headings
±5° and ±10°), and compares every view with the goal view by the distance of
scripts/probes/goal_pixels.py (patch-normalised 42×42 model views, the least mean absolute
difference over ±4 pixel shifts: what the agent sees, with lighting dropped). Per goal:

- ``same``: the median distance to views rendered at the trial start's jitter around the goal
  (0.05 m, 5°; 16 of them): how far the goal view is from itself;
- ``near``: the median distance to views 0.15-0.30 m from the goal at its heading ±5° (inside
  the 0.5 m success region, where the stack ends a median 0.12-0.20 m from its target);
- ``out``: the least distance to any view more than 0.5 m from the goal, and that view's
  distance from the goal (``at m``);
- ``alias``: ``out`` / ``near``. Under 1, the room holds a view outside the success region
  that is nearer the goal view in pixels than views inside it: from the goal image alone, by
  pixels, that place is as good a guess as the goal's own.

With ``--runs`` (evaluation folders of that file) each episode's successes pooled over the
runs are printed beside it, then the successes split at ``alias`` < 1. Poses are the
simulator's, read for the report only: no agent reads one, and nothing here chooses a
setting. The ``again`` column is the goal view rendered a second time at its own pose: 0 if
the renders are deterministic. Positive control (``--control``): each goal moved onto the
nearest free lattice pose and nothing excluded around it, so the search must find the goal's
own view (``out`` 0 at 0 m).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from vaimitate.config import EnvConfig
from vaimitate.navigate.episodes import load_episodes
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import World

sys.path.insert(0, str(Path(__file__).parent))
from goal_pixels import patch_normalise, pixel_distance  # noqa: E402

SHIFT = 4
"""horizontal pixel shifts the distance allows (goal_pixels.py: half a turn is ~4 pixels)"""


class Views:
    """Patch-normalised model views rendered at poses of the default room."""

    def __init__(self, world: World):
        self.world = world

    def __call__(self, poses: np.ndarray) -> np.ndarray:
        """poses: (N, 3) -> (N, 42, 42) float32."""
        cam = self.world.camera
        rgb = np.stack([cam.render(float(x), float(y), float(h)) for x, y, h in poses])
        return patch_normalise(to_model_view(rgb))

    def free(self, poses: np.ndarray) -> np.ndarray:
        """(N, 3) -> the rows where the robot fits."""
        ok = [self.world.is_free(float(x), float(y), float(h)) for x, y, h in poses]
        return poses[np.asarray(ok, bool)]


def lattice(half: tuple[float, float], step: float, heading: float) -> np.ndarray:
    """(N, 3) poses on a grid over the room's floor, all facing ``heading``."""
    xs = np.arange(-half[0] + step / 2, half[0], step)
    ys = np.arange(-half[1] + step / 2, half[1], step)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, heading)], 1)


def around(centres: np.ndarray, step: float) -> np.ndarray:
    """(K, 3) -> (K * 45, 3): each pose moved by -step..step/2 in x and y, turned ±5°, ±10°."""
    d = np.array([-step / 2, 0.0, step / 2])
    turns = np.radians([-10.0, -5.0, 0.0, 5.0, 10.0])
    dx, dy, dh = (a.ravel() for a in np.meshgrid(d, d, turns, indexing="ij"))
    return (centres[:, None, :] + np.stack([dx, dy, dh], 1)[None]).reshape(-1, 3)


def ring(goal: np.ndarray, rng: np.random.Generator, lo: float, hi: float, deg: float, n: int):
    """(n, 3) poses lo..hi metres from the goal in random directions, heading ±deg off."""
    r, a = rng.uniform(lo, hi, n), rng.uniform(-math.pi, math.pi, n)
    h = goal[2] + np.radians(rng.uniform(-deg, deg, n))
    return np.stack([goal[0] + r * np.cos(a), goal[1] + r * np.sin(a), h], 1)


def alias(
    views: Views, goal: np.ndarray, half, step: float, refine: int, seed: int, exclude: float
) -> dict:
    """The figures of the module docstring for one goal pose (3,), views within ``exclude``
    metres of it left out of ``out``."""
    rng = np.random.default_rng(seed)
    g = views(goal[None])[0]
    jitter = goal + np.c_[rng.normal(0, 0.05, (16, 2)), np.radians(rng.uniform(-5, 5, 16))]
    same = pixel_distance(g, views(views.free(jitter)), SHIFT)
    near = pixel_distance(g, views(views.free(ring(goal, rng, 0.15, 0.30, 5.0, 16))), SHIFT)
    grid = views.free(lattice(half, step, goal[2]))
    grid = grid[np.hypot(*(grid[:, :2] - goal[:2]).T) >= exclude]
    d = pixel_distance(g, views(grid), SHIFT)
    fine = views.free(around(grid[np.argsort(d)[:refine]], step))
    fine = fine[np.hypot(*(fine[:, :2] - goal[:2]).T) >= exclude]
    d_fine = pixel_distance(g, views(fine), SHIFT)
    poses, dist = np.concatenate([grid, fine]), np.concatenate([d, d_fine])
    best = int(np.argmin(dist))
    return {
        "same": float(np.median(same)),
        "near": float(np.median(near)),
        "out": float(dist[best]),
        "at_m": float(np.hypot(*(poses[best, :2] - goal[:2]))),
        "alias": float(dist[best] / np.median(near)),
        "again": float(pixel_distance(g, views(goal[None]), SHIFT)[0]),
    }


def successes(runs: list[Path]) -> dict[str, list[int]]:
    wins: dict[str, list[int]] = defaultdict(list)
    for run in runs:
        for t in json.loads((run / "trials.json").read_text()):
            wins[t["episode"]].append(int(t["success"]))
    return wins


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", required=True, help="an episode file's name or path")
    ap.add_argument("--runs", nargs="*", type=Path, default=[], help="its evaluation folders")
    ap.add_argument("--step", type=float, default=0.15, help="lattice spacing (m)")
    ap.add_argument("--refine", type=int, default=24, help="lattice views rendered around")
    ap.add_argument("--control", action="store_true", help="goals at the lattice's own poses")
    args = ap.parse_args()
    _, episodes = load_episodes(args.episodes)
    world = World(EnvConfig())
    half = world.room.half
    views = Views(world)
    goals = [(e.name, np.asarray(e.goal, np.float64)) for e in episodes]
    exclude = 0.5 + 1e-9
    if args.control:  # each goal on its nearest free lattice pose, nothing left out
        exclude = 0.0
        for i, (n, g) in enumerate(goals):
            grid = views.free(lattice(half, args.step, g[2]))
            goals[i] = (n, grid[np.argmin(np.hypot(*(grid[:, :2] - g[:2]).T))])
    wins = successes(args.runs)
    print(f"{args.episodes}: {len(goals)} goals, lattice {args.step} m, refine {args.refine}"
          f"{', control' if args.control else ''}")  # fmt: skip
    print(f"{'episode':<8} {'same':>5} {'near':>5} {'out':>5} {'at m':>5} {'alias':>6} "
          f"{'again':>6}  successes")  # fmt: skip
    rows = []
    for i, (name, goal) in enumerate(goals):
        r = alias(views, goal, half, args.step, args.refine, i, exclude)
        w = wins.get(name, [])
        rows.append((r["alias"] < 1, w))
        won = f"{sum(w)}/{len(w)}" if w else ""
        print(f"{name:<8} {r['same']:5.3f} {r['near']:5.3f} {r['out']:5.3f} {r['at_m']:5.2f} "
              f"{r['alias']:6.2f} {r['again']:6.3f}  {won}", flush=True)  # fmt: skip
    if wins:
        for flag, label in ((True, "alias < 1"), (False, "alias >= 1")):
            w = [x for a, ws in rows if a == flag for x in ws]
            n = sum(a == flag for a, _ in rows)
            print(f"{label}: {n} episodes, {sum(w)}/{len(w)} successes")
    world.close()


if __name__ == "__main__":
    main()
