"""The `nav` stack's speed: graph build and per-view planning, against the bare paths.

    python bench/bench_nav.py --checkpoint runs/nav-ours-s0/checkpoints/last.ckpt \
        --data data/exploration --views 300

Graph build (closures only, no cache): ours is the verified closures (chunked top-k candidates,
the head on each, the aligned-window check); the bare one is the unverified mutual nearest
neighbours over the same features (the same F x F similarities, no head, no check).
The metric map (posegraph.py, for ``nav.map_home``) against the bare path it starts from, each
segment's odometry alone, and read back from its cache (``map_cached_s``; the whole agent's
build with every cache warm is ``agent_build_cached_s``); ``map_check_s`` the planner's graph
rebuilt without the closures the map drops (``nav.map_check``). Per view: ours is
``NavAgent.act`` (encode, re-localise, stop test, plan, waypoint, controller) on recorded views
of the dataset; the bare one is what every learned agent pays per view, the encoding (φ, or the
reach stage's pixel encoder: what the nodes hold) and one similarity search over the nodes.
Rendering is left out of both.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from vaimitate.config import NavConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.odometry import catalog_odometry
from vaimitate.learn.reach_stage import reads_rgb, stage_frames, view_features
from vaimitate.navigate.nav import posegraph
from vaimitate.navigate.nav.build import make_nav_agent, metric_map, node_features
from vaimitate.navigate.nav.cache import Cache
from vaimitate.navigate.nav.closures import per_frame, verified_closures
from vaimitate.navigate.nav.neighbours import mutual_neighbours
from vaimitate.navigate.nav.scores import HeadScore
from vaimitate.navigate.nav.topo import TopoMemory, top_k


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", type=Path, required=True)
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--views", type=int, default=300)
    args = ap.parse_args(argv)
    cfg = NavConfig(data=str(args.data))
    system = load_system(args.checkpoint)
    cat = load_catalog(args.data)
    start = time.perf_counter()
    cache = Cache(args.data)
    u = node_features(system, args.checkpoint, cache, cat)
    features_s = time.perf_counter() - start
    scorer = HeadScore(system, system.reach_heads)
    start = time.perf_counter()
    pairs, _ = verified_closures(scorer, u, cat.segment, cfg)
    ours_build = time.perf_counter() - start
    start = time.perf_counter()
    mutual = mutual_neighbours(u, cat.segment, 5, 0.5, min_gap=10)
    bare_build = time.perf_counter() - start
    start = time.perf_counter()  # the closures_per_frame step alone, on as many candidates
    per_frame(np.arange(len(mutual)), mutual, max(cfg.graph.closures_per_frame, 1), len(u))
    spread_s = time.perf_counter() - start

    local = catalog_odometry(cat)  # the bare map: each segment's own odometry, unjoined
    start = time.perf_counter()
    catalog_odometry(cat)
    bare_map = time.perf_counter() - start
    start = time.perf_counter()  # the metric map nav.map_home homes on (posegraph.py)
    _, _, kept = posegraph.solve(local, cat.segment, pairs)
    map_s = time.perf_counter() - start
    start = time.perf_counter()  # nav.map_check: the planner's graph without what it drops
    checked = pairs[posegraph.checked(cat.segment, pairs, kept)]
    TopoMemory.build(u, cat.action, cat.segment, checked, cfg.graph.closure_cost)
    check_s = time.perf_counter() - start

    metric_map(cat, pairs, cache)  # solved, or read, and cached: the next read is warm
    start = time.perf_counter()
    metric_map(cat, pairs, cache)
    map_cached_s = time.perf_counter() - start
    make_nav_agent(system, args.checkpoint, cfg)
    start = time.perf_counter()  # every cache warm: what each evaluation pays to start
    agent = make_nav_agent(system, args.checkpoint, cfg)
    agent_cached_s = time.perf_counter() - start
    kind = "rgb" if reads_rgb(system.reach_heads) else "pixels"  # what the agent's views are
    frames = stage_frames(cat, args.data / ".cache", kind)
    rng = np.random.default_rng(0)
    agent.reset(frames[int(rng.integers(len(frames)))], rng)
    views = frames[np.arange(args.views) % len(frames)]
    start = time.perf_counter()
    for v in views:
        agent.act(v)
        agent.homing = None  # a stop starts homing, whose views cost nothing: time full views
    ours_step = (time.perf_counter() - start) / len(views)
    start = time.perf_counter()
    for v in views:
        q = view_features(system, system.reach_heads, v[None])[0]
        top_k(u @ q, cfg.localise.nearest)
    bare_step = (time.perf_counter() - start) / len(views)
    res = {
        "frames": len(u),
        "features_s": round(features_s, 2),
        "graph_build_s": round(ours_build, 2),
        "bare_mutual_build_s": round(bare_build, 2),
        "per_frame_s": round(spread_s, 3),
        "map_s": round(map_s, 2),
        "bare_odometry_s": round(bare_map, 3),
        "map_cached_s": round(map_cached_s, 3),
        "agent_build_cached_s": round(agent_cached_s, 2),
        "map_check_s": round(check_s, 3),
        "map_checked_closures": len(checked),
        "closures": len(pairs),
        "bare_closures": len(mutual),
        "ratio_build_vs_bare": round(ours_build / max(bare_build, 1e-9), 3),
        "ms_per_view": round(1000 * ours_step, 2),
        "bare_ms_per_view": round(1000 * bare_step, 2),
        "ratio_view_vs_bare": round(ours_step / max(bare_step, 1e-9), 3),
    }
    print(json.dumps(res, indent=1))
    print(f"graph build: ratio nav/bare {res['ratio_build_vs_bare']}")
    print(f"per view: ratio nav/bare {res['ratio_view_vs_bare']}")
    print(
        f"metric map: {res['map_s']} s, ratio to the segments' odometry alone "
        f"{round(map_s / max(bare_map, 1e-9), 1)}; read from its cache {res['map_cached_s']} s"
    )
    print(f"agent build, every cache warm: {res['agent_build_cached_s']} s")
    return res


if __name__ == "__main__":
    main()
