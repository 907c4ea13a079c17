"""Can the metric map tell the graph's wrong loop closures from the right ones? (what
``nav.graph.map_check`` rests on)

    .venv/bin/python scripts/probes/map_closures.py runs/px-ours-s0/checkpoints/last.ckpt \
        --data data/exploration

The nav agent's metric map (a pose graph, navigate's posegraph.py) places every segment by the
graph's loop closures, reweights them robustly and, at the end, marks as dropped every closure its
solution leaves more than ``cut_m`` or ``cut_deg`` apart. ``map_check`` plans without those.
This probe splits the graph's closures three ways: across segments and kept by the map, across
segments and dropped by it, and within one segment (the map cannot test those: a segment is rigid),
and prints each part's size and precision against the recorded poses (0.5 m, 45°, as evaluate's
``closure_precision``; the recorded poses are for this report only, the map reads none). It then
prints the precision and the map's connectivity of the graph without the dropped ones, for several
cuts.

Positive control: the same split with a known share of wrong closures injected (random pairs
of far-apart frames from different segments); the map should drop nearly all of them. Negative
control: the precision of all closures, which must equal evaluate's figure for the checkpoint.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from vaimitate.config import NavConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.odometry import catalog_odometry
from vaimitate.navigate.diagnosis import CLOSURE_DEG, CLOSURE_M, pose_error
from vaimitate.navigate.nav import posegraph
from vaimitate.navigate.nav.build import graph_closures, node_features
from vaimitate.navigate.nav.cache import Cache
from vaimitate.navigate.nav.scores import SCORES


def wrong(poses: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(E,) bool: the closure's two frames were recorded more than 0.5 m or 45° apart."""
    m, deg = pose_error(poses[pairs[:, 0]], poses[pairs[:, 1]])
    return (m > CLOSURE_M) | (deg > CLOSURE_DEG)


def report(name: str, bad: np.ndarray) -> str:
    n = len(bad)
    return f"{name:<34} {n:7d}  precision {1 - bad.mean():.4f}" if n else f"{name:<34}       0"


def split(
    local: np.ndarray, segment: np.ndarray, pairs: np.ndarray, cut: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(E,) bool masks: across segments and kept by the map, dropped by it (what
    ``nav.map_check`` leaves out: ``posegraph.checked``'s complement), within one segment."""
    _, _, keep = posegraph.solve(local, segment, pairs, cut_m=cut[0], cut_deg=cut[1])
    within = segment[pairs[:, 0]] == segment[pairs[:, 1]]
    return keep, ~posegraph.checked(segment, pairs, keep), within


def connected(n: int, pairs: np.ndarray, action_edges: np.ndarray) -> float:
    """Share of frames in the largest weakly connected set of the recorded moves + closures."""
    edges = np.concatenate([pairs, action_edges])
    mat = sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), (n, n))
    _, label = csgraph.connected_components(mat, directed=False)
    return float(np.bincount(label).max() / n)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    ap.add_argument("--inject", type=int, default=2000, help="wrong closures, positive control")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    cfg = NavConfig()
    system = load_system(args.checkpoint)
    cat = load_catalog(args.data)
    cache = Cache(args.data)
    u = node_features(system, args.checkpoint, cache, cat)
    scorer = SCORES[cfg.score](system, system.reach_heads)
    pairs = np.asarray(graph_closures(scorer, u, cat, cache, cfg), np.int64)
    poses = np.asarray(cat.pose, np.float64)
    segment = np.asarray(cat.segment)
    local = catalog_odometry(cat)
    n = len(poses)
    seq = np.flatnonzero(segment[:-1] == segment[1:])
    moves = np.stack([seq, seq + 1], 1)  # the recorded actions' edges
    bad = wrong(poses, pairs)
    print(f"{args.checkpoint}: {n} frames, {len(pairs)} closures")
    print(report("all closures (evaluate's figure)", bad))
    every = connected(n, pairs, moves)
    for cut in ((0.5, 45.0), (0.3, 30.0), (0.2, 20.0)):
        keep, drop, within = split(local, segment, pairs, cut)
        print(f"-- the map's cut {cut[0]} m, {cut[1]}°")
        print(report("  across, kept by the map", bad[keep]))
        print(report("  across, dropped by the map", bad[drop]))
        print(report("  within one segment", bad[within]))
        rest = ~drop
        print(
            report("  graph without the dropped", bad[rest])
            + f"  connected {connected(n, pairs[rest], moves):.4f}"
            + f" (all: {every:.4f})"
        )
    # positive control: far-apart random pairs from different segments, added as closures
    rng = np.random.default_rng(args.seed)
    fake = []
    while len(fake) < args.inject:
        i, j = rng.integers(0, n, 2)
        far = np.hypot(*(poses[i, :2] - poses[j, :2])) > 1.0
        if segment[i] != segment[j] and far:
            fake.append((min(i, j), max(i, j)))
    fake = np.asarray(fake, np.int64)
    both = np.concatenate([pairs, fake])
    injected = np.r_[np.zeros(len(pairs), bool), np.ones(len(fake), bool)]
    keep, drop, _ = split(local, segment, both, (0.5, 45.0))
    print(f"-- positive control: {len(fake)} wrong closures (> 1 m apart) injected, cut 0.5 m 45°")
    print(f"  injected dropped by the map: {drop[injected].mean():.4f}")
    print(report("  real closures kept by the map", wrong(poses, both)[keep & ~injected]))


if __name__ == "__main__":
    main()
