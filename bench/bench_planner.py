"""The episode planner's speed: A* with the ``bearing`` bound against the ``max`` bound before it.

    python bench/bench_planner.py --episodes dev dev2 dev3 extended

Every episode check (`vaimitate evaluate`, `tests/test_evaluate.py`) and every trial's shortest
path (for SPL) runs `sim.planner.shortest_path` in the real room, collisions included. Both
bounds are admissible, so both must give the same lengths; the bench checks that and prints
the time of each and their ratio, per file and in all. The bare path is the same search with
the older, weaker bound (a breadth-first search is too slow at 20-40 actions to time). Each
file starts from an empty collision memo (``World.free_cells``, shared by a file's searches as in
`vaimitate evaluate`); the ``bearing`` search is also timed with the memo emptied before every
path, to show what sharing it saves.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

from vaimitate.config import EnvConfig, EvalConfig
from vaimitate.navigate.episodes import file_checks, load_episodes
from vaimitate.sim.planner import shortest_path
from vaimitate.sim.world import World


def time_file(world: World, name: str, bound: str, share: bool = True) -> tuple[float, list[int]]:
    """(seconds, path lengths) of one episodes file's shortest paths under ``bound``, from an
    empty collision memo (``share`` False: emptied before every path)."""
    cfg = file_checks(dataclasses.replace(EvalConfig(), episodes=name))
    _, episodes = load_episodes(name)
    world.free_cells.clear()
    t = time.perf_counter()
    lengths = []
    for ep in episodes:
        if not share:
            world.free_cells.clear()
        path = shortest_path(world, ep.start, ep.region(cfg), cfg.max_path, bound=bound)
        lengths.append(len(path or []))
    return time.perf_counter() - t, lengths


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", nargs="+", default=["dev", "dev2", "dev3", "extended"])
    args = ap.parse_args(argv)
    world = World(EnvConfig())
    res: dict = {"files": {}}
    for name in args.episodes:
        ours, ours_len = time_file(world, name, "bearing")
        bare, bare_len = time_file(world, name, "max")
        alone, alone_len = time_file(world, name, "bearing", share=False)
        if not ours_len == bare_len == alone_len:
            raise SystemExit(f"{name}: the bounds disagree: {ours_len} against {bare_len}")
        res["files"][name] = {
            "paths": len(ours_len),
            "bearing_s": ours,
            "max_s": bare,
            "bearing_unshared_s": alone,
        }
    res["bearing_s"] = sum(f["bearing_s"] for f in res["files"].values())
    res["max_s"] = sum(f["max_s"] for f in res["files"].values())
    res["bearing_unshared_s"] = sum(f["bearing_unshared_s"] for f in res["files"].values())
    res["ratio_bearing_vs_max"] = res["bearing_s"] / res["max_s"]
    res["ratio_shared_vs_unshared"] = res["bearing_s"] / res["bearing_unshared_s"]
    print(json.dumps(res, indent=1))
    for name, f in res["files"].items():
        print(f"{name}: {f['paths']} paths, bearing {f['bearing_s']:.2f} s against max "
              f"{f['max_s']:.2f} s: ratio {f['bearing_s'] / f['max_s']:.3f}")  # fmt: skip
    print(f"all: ratio bearing/max {res['ratio_bearing_vs_max']:.3f} (the same lengths)")
    print(
        f"all: the memo shared within a file {res['bearing_s']:.2f} s against emptied before every "
        f"path {res['bearing_unshared_s']:.2f} s: ratio {res['ratio_shared_vs_unshared']:.3f}"
    )
    return res


if __name__ == "__main__":
    main()
