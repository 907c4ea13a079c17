"""Loop-closure probe: precision and graph connectivity against the closure threshold.

    .venv/bin/python scripts/probes/closures.py runs/abl-today-s0/checkpoints/last.ckpt \
        --data data/exploration --candidates 8 --stride 2

For every candidate pair (the nav graph's step 1) it computes the head's P(same place) and the
aligned-window median P(reachable), then, per threshold: how many closures pass, their
precision against the recorded poses (0.5 m, 45°; for diagnosis only), and the share of nodes
in the graph's largest strongly connected component (a planner can only reach a goal inside
it). The positive control is the same sweep with the pose truth as the score (precision 1.0:
what a perfect head would give), and ``mutual`` the unverified candidates (``nav.closures=mutual``).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import torch
from scipy.sparse import csgraph

from vaimitate.config import NavConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.navigate.graph import verify
from vaimitate.navigate.memory import TopoMemory
from vaimitate.navigate.nav_build import node_features
from vaimitate.navigate.neighbours import mutual_neighbours
from vaimitate.navigate.scores import SCORES, both_ways


def candidates(u: np.ndarray, segment: np.ndarray, k: int, stride: int, min_gap: int) -> np.ndarray:
    """(C, 2) pairs i < j: every stride-th frame with its k most similar frames (the first
    design of the graph's step 1; the graph now takes mutual neighbours)."""
    x, seg, idx = torch.from_numpy(u), torch.from_numpy(segment), torch.arange(len(u))
    out = []
    for lo in range(0, len(u), 1024 * stride):
        rows = idx[lo : lo + 1024 * stride : stride]
        cos = x[rows] @ x.T  # (c, F)
        cos[(seg[rows, None] == seg[None]) & ((rows[:, None] - idx[None]).abs() < min_gap)] = -2
        top = cos.topk(k, dim=1).indices
        out.append(torch.stack([rows[:, None].expand_as(top), top], -1).reshape(-1, 2))
    return np.unique(np.sort(torch.cat(out).numpy(), axis=1), axis=0)


def largest_component(u: np.ndarray, action: np.ndarray, pairs: np.ndarray) -> float:
    graph = TopoMemory.build(u, action, pairs)
    _, labels = csgraph.connected_components(graph.cost, directed=True, connection="strong")
    return float(np.bincount(labels).max() / len(u))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    ap.add_argument("--candidates", type=int, default=8)
    ap.add_argument("--stride", type=int, default=2)
    ap.add_argument("--window", type=int, default=2)
    ap.add_argument("--score", default="head")
    args = ap.parse_args()
    system = load_system(args.checkpoint)
    cat = load_catalog(args.data)
    _, u = node_features(system, args.checkpoint, args.data, cat)
    scorer = SCORES[args.score](system, system.reach_heads)
    cfg = dataclasses.replace(NavConfig(), min_gap=20)
    pairs = candidates(u, cat.segment, args.candidates, args.stride, cfg.min_gap)
    near = np.concatenate(
        [
            both_ways(scorer.near, u[pairs[lo : lo + 65536, 0]], u[pairs[lo : lo + 65536, 1]])
            for lo in range(0, len(pairs), 65536)
        ]
    )
    checked = verify(scorer, u, cat.segment, pairs, args.window)
    m, deg = pose_error(cat.pose[pairs[:, 0]], cat.pose[pairs[:, 1]])
    right = (m <= 0.5) & (deg <= 45)
    print(f"{len(pairs)} candidates, {right.mean():.3f} of them right (0.5 m, 45 deg)")
    print("score    thr   closures  precision  largest-SCC")
    for name, score in (("head", np.minimum(near, checked)), ("center", near)):
        for thr in (0.3, 0.5, 0.6, 0.7, 0.8, 0.9):
            keep = score >= thr
            if keep.sum() == 0:
                continue
            scc = largest_component(u, cat.action, pairs[keep])
            print(f"{name:7s} {thr:4.1f} {keep.sum():9d} {right[keep].mean():10.4f} {scc:12.3f}")
    scc = largest_component(u, cat.action, pairs[right])
    print(f"truth        {right.sum():9d} {1.0:10.4f} {scc:12.3f}   (positive control)")
    mutual = mutual_neighbours(u, cat.segment, 5, 0.5, min_gap=10)  # the nav graph's step 1
    mm, md = pose_error(cat.pose[mutual[:, 0]], cat.pose[mutual[:, 1]])
    prec = ((mm <= 0.5) & (md <= 45)).mean()
    scc = largest_component(u, cat.action, mutual)
    print(f"mutual       {len(mutual):9d} {prec:10.4f} {scc:12.3f}   (unverified)")
    mnear = both_ways(scorer.near, u[mutual[:, 0]], u[mutual[:, 1]])
    mchecked = verify(scorer, u, cat.segment, mutual, args.window)
    mright = (mm <= 0.5) & (md <= 45)
    for thr in (0.3, 0.5, 0.6, 0.7):
        keep = np.minimum(mnear, mchecked) >= thr
        scc = largest_component(u, cat.action, mutual[keep])
        print(f"mutual+head {thr:4.1f} {keep.sum():9d} {mright[keep].mean():10.4f} {scc:12.3f}")
    print(f"no closures  {0:9d} {'-':>10s} {largest_component(u, cat.action, pairs[:0]):12.3f}")


if __name__ == "__main__":
    main()
