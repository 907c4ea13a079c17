"""What the homing labels (policy_target=odometry, learn/homing.py) ask of a policy, and what a
goal-blind policy scores on them: the baselines that val/policy_acc_homing must beat.

    .venv/bin/python scripts/probes/homing_labels.py --data data/exploration

On the validation windows of the default fit (seed 0, T = 20, goal = the window's last frame),
by steps to the goal h = T - t:
- how often the homing label equals the recorded action (positive control: 1.000 at h = 1,
  where the goal is the next frame);
- the score of copying the recorded previous action, and of the best single action at each h
  (no goal read): what a policy that ignores the goal can reach on the homing labels.
Reads only the recorded actions (no frames, no model). With ``--checkpoint CKPT`` (repeatable)
it also scores each checkpoint's policy on the same windows by h, against both labels:

    .venv/bin/python scripts/probes/homing_labels.py --data data/exploration \
        --checkpoint runs/abl-today-s0/checkpoints/last.ckpt \
        --checkpoint runs/abl-homing-s0/checkpoints/last.ckpt
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from vaimitate.config import ACTION_NAMES, FitConfig
from vaimitate.data.datamodule import WindowDataModule, window_starts
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.homing import homing_actions
from vaimitate.learn.odometry import env_steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--checkpoint", type=Path, action="append", default=[])
    args = ap.parse_args()
    cfg = FitConfig(seed=args.seed)
    dm = WindowDataModule(args.data, cfg)
    T = cfg.window
    starts = window_starts(dm.val_spans, T, None)
    action = np.stack([dm.cat.action[s : s + T] for s in starts])  # (W, T)
    same = np.array([s > 0 and dm.cat.segment[s - 1] == dm.cat.segment[s] for s in starts])
    first_prev = np.where(same, dm.cat.action[np.maximum(starts - 1, 0)], -1)
    prev = np.concatenate([first_prev[:, None], action[:, :-1]], 1)
    homing = homing_actions(torch.from_numpy(action), *env_steps(dm.cat.env)).numpy()
    print(f"{len(starts)} validation windows of {T} steps (seed {args.seed})")
    share = np.bincount(homing.ravel(), minlength=len(ACTION_NAMES)) / homing.size
    print(
        "homing labels: "
        + ", ".join(f"{n} {p:.3f}" for n, p in zip(ACTION_NAMES, share, strict=True))
    )
    print(
        f"overall: recorded = homing {np.mean(action == homing):.3f}; copy the previous "
        f"recorded action {np.mean(prev == homing):.3f}; best single action "
        f"{share.max():.3f}"
    )
    print("h  recorded=homing  copy-prev  best-single")
    for h in (1, 2, 3, 5, 10, 15, 20):
        t = T - h
        best = np.bincount(homing[:, t], minlength=len(ACTION_NAMES)).max() / len(homing)
        print(
            f"{h:<2d} {np.mean(action[:, t] == homing[:, t]):15.3f}  "
            f"{np.mean(prev[:, t] == homing[:, t]):9.3f}  {best:11.3f}"
        )
    for ckpt in args.checkpoint:
        policy_by_horizon(ckpt, args.data)


@torch.no_grad()
def policy_by_horizon(ckpt: Path, data: Path) -> None:
    """A checkpoint's policy on its own validation windows: accuracy against the recorded and
    the homing labels at h = 1, 2, 3, 5, 10, 15, 20 (argmax; the LSTM from a zero state)."""
    system = load_system(ckpt).eval()
    dm = WindowDataModule(data, system.cfg)
    dm.setup("fit")
    hits = {"recorded": [], "homing": []}
    for batch in dm.val_dataloader():
        out = system.compute_losses(batch)
        pred = out.policy_logits.argmax(-1).view(batch.action.shape)
        homing = homing_actions(batch.action, *env_steps(system.env))
        hits["recorded"].append((pred == batch.action).numpy())
        hits["homing"].append((pred == homing).numpy())
    print(f"{ckpt}:")
    for name, h in hits.items():
        acc = np.concatenate(h).mean(0)  # (T,) by step
        T = len(acc)
        cells = "  ".join(f"h={k} {acc[T - k]:.3f}" for k in (1, 2, 3, 5, 10, 15, 20) if k <= T)
        print(f"  vs {name:8s} all {acc.mean():.3f}  {cells}")


if __name__ == "__main__":
    main()
