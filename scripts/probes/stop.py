"""How well does φ tell "at the goal" from "elsewhere", and does it know how far away it is?

    .venv/bin/python scripts/probes/stop.py runs/ours-c-n/checkpoints/last.ckpt
    .venv/bin/python scripts/probes/stop.py runs/ours-c-n/checkpoints/last.ckpt --control

Every pair of frames in each validation batch (across its windows), labelled by pose as fit
labels them (``stop_pairs: pose``: near = within 0.5 m and 45°, far = otherwise). Prints the
checkpoint's stored threshold against those labels, the threshold and the share of near pairs
under it for a few far-pair budgets, then the mean unit distance of pairs with headings within
45° by how far apart they are (a place metric would grow with the metres).

Positive control (``--control``): the recorded poses as the features (x, y and the heading's
cos and sin, Euclidean distance), a place metric by construction: its mean distance must grow
with the metres in every band, and a far budget must leave most near pairs under the cut.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from common import load, parser  # scripts/probes/common.py


def main() -> None:
    ap = parser()
    ap.add_argument("--control", action="store_true", help="positive control: poses as features")
    args = ap.parse_args()
    system, dm = load(args)
    dist, metres, degrees = [], [], []
    with torch.no_grad():
        for b in dm.val_dataloader():
            pose = b.pose.flatten(0, 1)
            if args.control:  # the answer key as the code: (N, 4) x, y, cos, sin
                yaw = pose[:, 2:]
                unit = torch.cat([pose[:, :2], 0.5 * yaw.cos(), 0.5 * yaw.sin()], 1)
            else:
                unit = F.normalize(system.encode(b.obs.flatten(0, 1)).float(), dim=-1)  # (N, D)
            i, j = torch.triu_indices(len(pose), len(pose), 1)
            dist.append((unit[i] - unit[j]).norm(dim=-1))
            metres.append((pose[i, :2] - pose[j, :2]).norm(dim=-1))
            turn = pose[i, 2] - pose[j, 2]
            degrees.append(torch.rad2deg(torch.atan2(turn.sin(), turn.cos()).abs()))
    d, m, deg = (torch.cat(x).numpy() for x in (dist, metres, degrees))
    near = (m < system.cfg.stop_m) & (deg < system.cfg.stop_deg)
    thr = float(system.stop_threshold)
    print(f"{len(d)} pairs, {near.mean():.3f} near by pose")
    if not args.control:
        print(
            f"stored threshold {thr:.4f} ({system.cfg.stop_pairs} pairs): "
            f"near under {np.mean(d[near] < thr):.3f}, far under {np.mean(d[~near] < thr):.3f}"
        )
    for rate in (0.001, 0.005, 0.01, 0.02, 0.05):
        cut = float(np.quantile(d[~near], rate))
        print(f"far budget {rate}: threshold {cut:.3f}, near under {np.mean(d[near] < cut):.3f}")
    print("headings within 45°, by distance apart: pairs, mean and 10th percentile unit distance")
    for lo, hi in ((0, 0.5), (0.5, 1), (1, 2), (2, 3), (3, 5), (5, math.inf)):
        band = (m >= lo) & (m < hi) & (deg < 45)
        if band.any():
            print(
                f"  {lo}-{hi} m: {band.sum():7d}  {d[band].mean():.3f}  "
                f"{np.quantile(d[band], 0.1):.3f}"
            )


if __name__ == "__main__":
    main()
