"""Loop-closure verification probe: precision of the kept closures against the check's window
and its statistic, at the nav graph's cap.

    .venv/bin/python scripts/probes/closure_verify.py runs/px-ours-s0/checkpoints/last.ckpt

The nav graph (graph.py) keeps the best ``max_closures`` mutual-neighbour candidates by
min(P(same place), the median over aligned offsets -window..window of P(reachable)). This
probe scores every candidate once per offset up to ``--max-window`` and, for each variant of
the check (window 0-4; median, mean, min and 25th percentile), prints the precision of the best
N candidates against the recorded poses (0.5 m, 45°: diagnosis only, no agent reads a pose)
and the share of frames in the largest strongly connected component at that N. The positive
control is the pose truth as the score (precision 1.0), the negative control a random order
(the candidates' base rate). ``<=k/frame`` rows keep the best first while both frames have
fewer than k kept closures (graph.per_frame, ``nav.closures_per_frame``). The graph's own
setting is the row ``median w=2``; its precision at the cap equals the one `evaluate` prints
for the graph (the check on the probe).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from vaimitate.config import NavConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.navigate.graph import offset_scores, per_frame
from vaimitate.navigate.nav_build import node_features
from vaimitate.navigate.neighbours import mutual_neighbours
from vaimitate.navigate.scores import SCORES, both_ways

sys.path.insert(0, str(Path(__file__).parent))
from closures import largest_component  # noqa: E402  scripts/probes/closures.py

STATS = {
    "median": lambda s: np.nanmedian(s, axis=1),
    "mean": lambda s: np.nanmean(s, axis=1),
    "min": lambda s: np.nanmin(s, axis=1),
    "q25": lambda s: np.nanquantile(s, 0.25, axis=1),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    ap.add_argument("--max-window", type=int, default=4)
    ap.add_argument("--caps", type=int, nargs="+", default=[25000, 50000, 75000])
    ap.add_argument("--per-node", type=int, nargs="+", default=[1, 2, 3])
    args = ap.parse_args()
    cfg = NavConfig()
    system = load_system(args.checkpoint)
    cat = load_catalog(args.data)
    _, u = node_features(system, args.checkpoint, args.data, cat)
    scorer = SCORES[cfg.score](system, system.reach_heads)
    pairs = mutual_neighbours(u, cat.segment, cfg.candidates, cfg.closure_dist, cfg.min_gap)
    near = np.concatenate(
        [
            both_ways(scorer.near, u[pairs[lo : lo + 65536, 0]], u[pairs[lo : lo + 65536, 1]])
            for lo in range(0, len(pairs), 65536)
        ]
    )
    keep = near >= cfg.closure_p  # the graph's step 2 gate
    pairs, near = pairs[keep], near[keep]
    w_max = args.max_window
    scores = np.concatenate(  # in the graph's chunks of 65,536 pairs (graph.verified_closures)
        [
            offset_scores(scorer, u, cat.segment, pairs[lo : lo + 65536], w_max)
            for lo in range(0, len(pairs), 65536)
        ]
    )
    m, deg = pose_error(cat.pose[pairs[:, 0]], cat.pose[pairs[:, 1]])
    right = (m <= 0.5) & (deg <= 45)
    print(f"{len(pairs)} past P(same) >= {cfg.closure_p}, {right.mean():.3f} right")
    caps = "  ".join(f"prec@{c // 1000}k scc@{c // 1000}k" for c in args.caps)
    print(f"{'variant':25s} {'valid':>8s}  {caps}")
    rng = np.random.default_rng(0)
    variants = {"truth (positive control)": right.astype(np.float32) + near * 1e-3}
    variants["random (negative control)"] = rng.random(len(pairs)).astype(np.float32)
    for w in range(w_max + 1):
        sub = scores[:, w_max - w : w_max + w + 1]
        for name, stat in STATS.items():
            if w == 0 and name != "median":
                continue
            checked = stat(sub)
            gate = checked >= cfg.closure_p
            variants[f"{name} w={w}"] = np.where(gate, np.minimum(checked, near), -1.0)
    orders = {k: np.argsort(-s, kind="stable") for k, s in variants.items()}
    for name in ("median w=2", "median w=1", "truth (positive control)"):
        for limit in args.per_node:
            s = variants[name]
            order = orders[name][s[orders[name]] >= 0]
            variants[f"{name} <={limit}/frame"] = s
            orders[f"{name} <={limit}/frame"] = per_frame(order, pairs, limit, len(u))
    for name, s in variants.items():
        order = orders[name]
        cells = []
        for cap in args.caps:
            top = order[:cap][s[order[:cap]] >= 0]
            scc = largest_component(u, cat.action, pairs[top])
            cells.append(f"{right[top].mean():8.4f} {scc:7.3f}")
        valid = int((s[order] >= 0).sum())
        print(f"{name:25s} {valid:8d}  " + "  ".join(cells), flush=True)


if __name__ == "__main__":
    main()
