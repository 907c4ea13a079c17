"""Stop-label probe: the policy agents' stop threshold cut from each ``stop_pairs`` labelling of
one checkpoint's validation windows, and what each cut does on the pairs the agent meets.

    .venv/bin/python scripts/probes/stop_labels.py runs/nav-ours-s0/checkpoints/last.ckpt

For every labelling in learn/threshold.py ``PAIR_LABELS`` it cuts the threshold as fit does
(``stop_rule``, ``stop_far_rate``) over all the validation batches, then scores that threshold
against pose truth on the pairs of two different windows (the agent's case: its goal is never
in its own window; identical views left out): the share of near pairs under it (TPR) and of far
pairs under it (FPR). Poses label the report only. Positive control: the ``pose-across`` cut
meets its own far-rate budget on those pairs (FPR <= stop_far_rate, up to the far-pair
stride). Then evaluate each cut with ``vaimitate evaluate --set stop_threshold=<cut>``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from vaimitate.data.datamodule import WindowDataModule
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.threshold import PAIR_LABELS, STOP_RULES, across_pairs, labelled_pairs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    ap.add_argument("--batches", type=int, default=200, help="validation batches read")
    args = ap.parse_args()
    system = load_system(args.checkpoint).eval()
    cfg = system.cfg
    dm = WindowDataModule(args.data, cfg)
    dm.setup("validate")
    pairs: dict[str, tuple[list, list]] = {k: ([], []) for k in [*PAIR_LABELS, "truth"]}
    with torch.no_grad():
        for b, batch in enumerate(dm.val_dataloader()):
            if b >= args.batches:
                break
            phi = system.encode(batch.obs.flatten(0, 1)).view(*batch.obs.shape[:2], -1)
            for name in PAIR_LABELS:
                near, far = labelled_pairs(
                    name, phi, batch.pose, batch.action, system.env, cfg.stop_m, cfg.stop_deg
                )
                pairs[name][0].append(near)
                pairs[name][1].append(far)
            near, far = across_pairs(phi, batch.pose, cfg.stop_m, cfg.stop_deg)
            pairs["truth"][0].append(near)
            pairs["truth"][1].append(far)
    near_t, far_t = (torch.cat(x) for x in pairs["truth"])
    print(
        f"{b} validation batches; truth pairs (two windows, pose): {near_t.numel()} near, "
        f"{far_t.numel()} far; the checkpoint's own threshold "
        f"{float(system.stop_threshold):.4f} ({cfg.stop_pairs})"
    )
    rule = STOP_RULES[cfg.stop_rule]
    print("labels        near     far   threshold  TPR(truth)  FPR(truth)")
    for name in PAIR_LABELS:
        near, far = (torch.cat(x) for x in pairs[name])
        cut = rule(near, far, cfg.stop_far_rate)
        if cut is None:
            print(f"{name:12s} {near.numel():6d} {far.numel():7d}   none")
            continue
        tpr = float((near_t < cut.threshold).float().mean())
        fpr = float((far_t < cut.threshold).float().mean())
        print(
            f"{name:12s} {near.numel():6d} {far.numel():7d}   {cut.threshold:.4f}"
            f"     {tpr:.3f}       {fpr:.4f}"
        )


if __name__ == "__main__":
    main()
