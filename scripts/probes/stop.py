"""How well does φ tell "at the goal" from "elsewhere"? Stop thresholds with pairs labelled by pose.

    python scripts/probes/stop.py runs/ours-c-n/checkpoints/last.ckpt

All frame pairs of each validation window; near = within 0.5 m and 45° (the success region),
far = outside. Prints the checkpoint's stored threshold against those labels, then for a few
far-pair budgets the threshold and the share of near pairs under it.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import torch

from vaimitate.data.datamodule import WindowDataModule
from vaimitate.threshold import unit_distance
from vaimitate.train import load_system


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    args = ap.parse_args()
    system = load_system(args.checkpoint)
    dm = WindowDataModule(args.data, system.cfg)
    dm.setup("fit")
    dist, near = [], []
    with torch.no_grad():
        for b in dm.val_dataloader():
            phi = system.encode(b.obs.flatten(0, 1)).unflatten(0, b.obs.shape[:2])  # (B, T+1, D)
            i, j = torch.triu_indices(phi.shape[1], phi.shape[1], 1)
            dist.append(unit_distance(phi[:, i], phi[:, j]).flatten())
            gap_m = (b.pose[:, i, :2] - b.pose[:, j, :2]).norm(dim=-1)
            turn = (b.pose[:, i, 2] - b.pose[:, j, 2] + math.pi) % (2 * math.pi) - math.pi
            near.append(((gap_m < 0.5) & (turn.abs() < math.radians(45))).flatten())
    d, is_near = torch.cat(dist).numpy(), torch.cat(near).numpy()
    thr = float(system.stop_threshold)
    print(f"{len(d)} pairs, {is_near.mean():.3f} near by pose")
    print(f"stored threshold {thr:.4f}: near under {np.mean(d[is_near] < thr):.3f}, "
          f"far under {np.mean(d[~is_near] < thr):.3f}")
    for rate in (0.001, 0.005, 0.01, 0.02, 0.05):
        cut = float(np.quantile(d[~is_near], rate))
        print(f"far budget {rate}: threshold {cut:.3f}, near under {np.mean(d[is_near] < cut):.3f}")


if __name__ == "__main__":
    main()
