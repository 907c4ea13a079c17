"""Which episodes' goal views are nearly blank (a dark wall filling the view), so that no view
could place them: the pixel standard deviation of each goal view, per episode file.

    .venv/bin/python scripts/probes/goal_views.py > results/probes/goal_views.txt

Control: the same figure for the files' start views, which the episode checks require to show
no landmark of the goal's, but which are ordinary views of the room.
"""

from __future__ import annotations

import argparse

import numpy as np

from vaimitate.config import EnvConfig
from vaimitate.navigate.episodes import load_episodes
from vaimitate.sim.world import World

FILES = ("dev", "dev2", "dev3", "near", "default", "extended", "holdout")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blank", type=float, default=10.0, help="std under this is blank")
    ap.add_argument("--files", nargs="*", default=list(FILES))
    args = ap.parse_args()
    with World(EnvConfig()) as world:
        for name in args.files:
            _, episodes = load_episodes(name)
            goal = {e.name: float(world.camera.render(*e.goal).std()) for e in episodes}
            start = [float(world.camera.render(*e.start).std()) for e in episodes]
            blank = [f"{n} ({s:.1f})" for n, s in goal.items() if s < args.blank]
            print(
                f"{name}: {len(goal)} goals, median std {np.median(list(goal.values())):.1f}; "
                f"blank: {', '.join(blank) or 'none'}; start views (control) median "
                f"{np.median(start):.1f}, min {min(start):.1f}"
            )


if __name__ == "__main__":
    main()
