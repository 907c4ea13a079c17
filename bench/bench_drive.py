"""The map drive's speed (``nav.execute=map``): its per-trial set-up and its per-view cost,
against the macro agent it falls back on.

    python bench/bench_drive.py --checkpoint runs/px-ours-s0/checkpoints/last.ckpt \\
        --data data/exploration --trials 10 --views 300

Per trial (``reset``): ours builds the free cells, the lattice and its values to the goal
(map_drive.py); the bare path is the macro agent's reset (the goal's nodes and the graph's
costs to them), which the map agent also pays. Per view (``act``): both on the same recorded
views of the dataset, homing cleared after a stop so that every view is a full one. Rendering
is left out of both, both are warmed first, and each is timed twice in the order ABBA. Prints
the ratios.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from vaimitate.config import NavConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.reach_stage import reads_rgb, stage_frames
from vaimitate.navigate.nav.build import make_nav_agent


def _timed(agent, goals: np.ndarray, views: np.ndarray) -> tuple[float, float]:
    """(s per reset, s per view) over ``goals`` (one reset each) and ``views``."""
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for g in goals:
        agent.reset(g, rng)
    reset_s = (time.perf_counter() - start) / len(goals)
    agent.reset(goals[0], rng)
    start = time.perf_counter()
    for v in views:
        agent.act(v)
        agent.homing = None
    return reset_s, (time.perf_counter() - start) / len(views)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", type=Path, required=True)
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--views", type=int, default=300)
    args = ap.parse_args(argv)
    system = load_system(args.checkpoint)
    cat = load_catalog(args.data)
    cfg = NavConfig(data=str(args.data))
    macro = make_nav_agent(system, args.checkpoint, dataclasses.replace(cfg, execute="macro"))
    drive = make_nav_agent(system, args.checkpoint, dataclasses.replace(cfg, execute="map"))
    kind = "rgb" if reads_rgb(system.reach_heads) else "pixels"
    frames = stage_frames(cat, args.data / ".cache", kind)
    rng = np.random.default_rng(0)
    goals = frames[rng.integers(len(frames), size=args.trials)]
    views = frames[rng.integers(len(frames), size=args.views)]
    _timed(macro, goals[:1], views[:5]), _timed(drive, goals[:1], views[:5])  # warm both
    runs = {id(macro): [], id(drive): []}
    for agent in (macro, drive, drive, macro):  # ABBA: a drift in the machine's speed cancels
        runs[id(agent)].append(_timed(agent, goals, views))
    bare_reset, bare_view = np.mean(runs[id(macro)], axis=0)
    ours_reset, ours_view = np.mean(runs[id(drive)], axis=0)
    res = {
        "frames": len(frames),
        "lattice_states": int(drive.drive.lattice.moves.shape[0]),
        "reset_s": round(ours_reset, 3),
        "bare_reset_s": round(bare_reset, 3),
        "ratio_reset_vs_bare": round(ours_reset / max(bare_reset, 1e-9), 3),
        "ms_per_view": round(1000 * ours_view, 2),
        "bare_ms_per_view": round(1000 * bare_view, 2),
        "ratio_view_vs_bare": round(ours_view / max(bare_view, 1e-9), 3),
        "drove_views_last_run": drive.drive.drove,
    }
    print(json.dumps(res, indent=1))
    print(f"per trial: ratio map/macro {res['ratio_reset_vs_bare']}")
    print(f"per view: ratio map/macro {res['ratio_view_vs_bare']}")
    return res


if __name__ == "__main__":
    main()
