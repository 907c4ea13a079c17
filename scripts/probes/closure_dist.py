"""Mutual-neighbour closures against their feature distance: precision and connectivity.

    .venv/bin/python scripts/probes/closure_dist.py runs/nav-ours-s0/checkpoints/last.ckpt

The nav graph's step 1 (mutual 5 nearest neighbours under a unit distance) at several distance
cuts: how many closures, their precision against the recorded poses (0.5 m, 45°; diagnosis
only) and the share of nodes in the largest strongly connected component.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.navigate.nav_build import node_features
from vaimitate.navigate.neighbours import mutual_neighbours

sys.path.insert(0, str(Path(__file__).parent))
from closures import largest_component  # noqa: E402

ckpt = Path(sys.argv[1])
data = Path(sys.argv[2] if len(sys.argv) > 2 else "data/exploration")
system, cat = load_system(ckpt), load_catalog(data)
_, u = node_features(system, ckpt, data, cat)
pairs = mutual_neighbours(u, cat.segment, 5, 0.5, min_gap=10)
d = np.linalg.norm(u[pairs[:, 0]] - u[pairs[:, 1]], axis=1)
m, deg = pose_error(cat.pose[pairs[:, 0]], cat.pose[pairs[:, 1]])
right = (m <= 0.5) & (deg <= 45)
print("dist<  closures  precision  largest-SCC")
for cut in (0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5):
    keep = d < cut
    scc = largest_component(u, cat.action, pairs[keep])
    print(f"{cut:5.2f} {keep.sum():9d} {right[keep].mean():10.4f} {scc:12.3f}")
