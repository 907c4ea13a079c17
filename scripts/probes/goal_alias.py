"""Is a goal view unique in the room? A pixel oracle over rendered views, per episode.

    .venv/bin/python scripts/probes/goal_alias.py --episodes extended \
        --runs results/nav/px-ours-s{0,1,2}-extended-r19 > results/probes/goal-alias-extended.txt

Round 21 put most of the nav stack's failures on goals whose view the room repeats (periodic
wall textures). This asks the room itself, with no learned part. For each episode's goal it
renders the view at every free pose of a lattice over the room (``--step`` apart), all facing
the goal's heading (a view repeated by translation along a wall keeps its heading), and ranks
them by their distance to the goal view: the distance of scripts/probes/goal_pixels.py
(patch-normalised 42×42 model views, the least mean absolute difference over ±4 pixel shifts:
what the agent sees, with lighting dropped). Every goal gets the same search, so the ranks
compare across goals where raw distances do not (the least of a thousand distances is small
for any goal). Per goal:

- ``rank``: the rank of the nearest view more than 0.5 m from the goal (outside the success
  region) among all the lattice's views; 1 means the view in the room nearest the goal's, bar
  none, lies outside the region;
- ``out10``: how many of the 10 nearest views lie outside it;
- ``at m``: how far from the goal the nearest outside view is.

With ``--runs`` (evaluation folders of that file) each episode's successes pooled over the
runs are printed beside it, then the successes split at ``rank`` <= 3 (the room's own pixels
put an outside view among the goal's three nearest). Poses are the simulator's, read for the
report only: no agent reads one, and nothing here chooses a setting. Positive control
(``--control``): each goal moved onto its nearest free lattice pose, so the lattice holds the
goal view itself: the nearest view must be at distance 0 (``self``), inside the region.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from vaimitate.config import EnvConfig
from vaimitate.navigate.episodes import load_episodes
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import World

sys.path.insert(0, str(Path(__file__).parent))
from by_episode import load  # noqa: E402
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


def alias(views: Views, goal: np.ndarray, half: tuple[float, float], step: float) -> dict:
    """The figures of the module docstring for one goal pose (3,)."""
    g = views(goal[None])[0]
    grid = views.free(lattice(half, step, goal[2]))
    d = pixel_distance(g, views(grid), SHIFT)
    order = np.argsort(d, kind="stable")
    out = np.hypot(*(grid[order, :2] - goal[:2]).T) > 0.5
    first = int(np.argmax(out))
    return {
        "rank": first + 1,
        "out10": int(out[:10].sum()),
        "at_m": float(np.hypot(*(grid[order[first], :2] - goal[:2]))),
        "self": float(d[order[0]]),
        "views": len(grid),
    }


def successes(runs: list[Path]) -> dict[str, list[int]]:
    """{episode: its trials' outcomes (0/1)} over the runs (by_episode.py's loader)."""
    wins: dict[str, list[int]] = defaultdict(list)
    for t in load(runs, shuffle=False):
        wins[t["episode"]].append(int(t["success"]))
    return wins


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", required=True, help="an episode file's name or path")
    ap.add_argument("--runs", nargs="*", type=Path, default=[], help="its evaluation folders")
    ap.add_argument("--step", type=float, default=0.15, help="lattice spacing (m)")
    ap.add_argument("--control", action="store_true", help="goals on the lattice's own poses")
    args = ap.parse_args()
    _, episodes = load_episodes(args.episodes)
    world = World(EnvConfig())
    half = world.room.half
    views = Views(world)
    goals = [(e.name, np.asarray(e.goal, np.float64)) for e in episodes]
    if args.control:  # each goal on its nearest free lattice pose: the lattice holds its view
        for i, (n, g) in enumerate(goals):
            grid = views.free(lattice(half, args.step, g[2]))
            goals[i] = (n, grid[np.argmin(np.hypot(*(grid[:, :2] - g[:2]).T))])
    wins = successes(args.runs)
    print(f"{args.episodes}: {len(goals)} goals, lattice {args.step} m"
          f"{', control' if args.control else ''}")  # fmt: skip
    print(
        f"{'episode':<8} {'views':>6} {'rank':>5} {'out10':>5} {'at m':>5} {'self':>6}  successes"
    )
    rows = []
    for name, goal in goals:
        r = alias(views, goal, half, args.step)
        w = wins.get(name, [])
        rows.append((r["rank"] <= 3, w))
        won = f"{sum(w)}/{len(w)}" if w else ""
        print(f"{name:<8} {r['views']:6d} {r['rank']:5d} {r['out10']:5d} {r['at_m']:5.2f} "
              f"{r['self']:6.3f}  {won}", flush=True)  # fmt: skip
    if wins:
        for flag, label in ((True, "rank <= 3"), (False, "rank > 3")):
            w = [x for a, ws in rows if a == flag for x in ws]
            n = sum(a == flag for a, _ in rows)
            print(f"{label}: {n} episodes, {sum(w)}/{len(w)} successes")
    world.close()


if __name__ == "__main__":
    main()
