"""The stop threshold cut on pose-free labels against the one cut on the recorded poses.

    .venv/bin/python scripts/probes/stop_labels.py runs/ours-c-n/checkpoints/last.ckpt \
        --data data/exploration [--out docs/results/stop-labels.json]

fit cuts the policy agents' stop threshold on validation frame pairs labelled near or far
(``stop_pairs``): by the recorded poses (``pose``: within 0.5 m and 45 degrees) or by the
window's integrated actions (``odometry``: the same bounds, pairs of one window, no pose read;
the default). This probe labels the same validation windows of the checkpoint's own split both
ways with the product's code (learn/threshold.py ``labelled_pairs``, ``STOP_RULES``), and
prints each threshold with its share of near pairs under it (``val/near_under``) and of far
pairs (``far_under``), and how often the two labellings agree on the pairs they share.

Positive control: the odometry labels must agree with the pose labels on the pairs of one
window (a window is one segment, so its moves are exact in the kinematic room: agreement 1.0);
a labelling that read nothing of the motion (``steps``) must not.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
import torch.nn.functional as F
from common import load, parser  # scripts/probes/common.py

from vaimitate.learn.odometry import env_steps, window_odometry
from vaimitate.learn.threshold import STOP_RULES, _apart, labelled_pairs, within


def main() -> None:
    ap = parser()
    ap.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    args = ap.parse_args()
    system, dm = load(args)
    cfg, env = system.cfg, system.env
    pairs = {how: ([], []) for how in ("pose", "odometry", "steps")}
    agree, shared = 0, 0
    with torch.no_grad():
        for b in dm.val_dataloader():
            phi = F.normalize(system.encode(b.obs.flatten(0, 1)).float(), dim=-1)
            phi = phi.unflatten(0, b.obs.shape[:2])  # (B, T+1, D)
            for how, (near, far) in pairs.items():
                n, f = labelled_pairs(how, phi, b.pose, b.action, env, cfg.stop_m, cfg.stop_deg)
                near.append(n)
                far.append(f)
            # the control: within a window, both labellings see the same pairs
            odo = window_odometry(b.action, *env_steps(env)).double()
            pose = b.pose.double()
            steps = torch.arange(phi.shape[1])
            later = (steps[None, :] - steps[:, None]) >= 1
            by_odo = _near(odo, cfg.stop_m, cfg.stop_deg)[:, later]
            by_pose = _near(pose, cfg.stop_m, cfg.stop_deg)[:, later]
            agree += int((by_odo == by_pose).sum())
            shared += by_odo.numel()
    out = {"checkpoint": str(args.checkpoint), "stored_threshold": float(system.stop_threshold)}
    for how, (near, far) in pairs.items():
        near, far = torch.cat(near), torch.cat(far)
        cut = STOP_RULES[cfg.stop_rule](near, far, cfg.stop_far_rate)
        out[how] = {
            "near_pairs": near.numel(),
            "far_pairs": far.numel(),
            "threshold": None if cut is None else round(cut.threshold, 4),
            "near_under": None if cut is None else round(cut.near_under, 4),
            "far_under": None if cut is None else round(cut.far_under, 4),
        }
        print(f"{how:<9} {json.dumps(out[how])}")
    out["window_label_agreement_odometry_vs_pose"] = round(agree / max(shared, 1), 4)
    print(f"control: odometry and pose agree on {out['window_label_agreement_odometry_vs_pose']}"
          " of the within-window pairs (1.0 expected in the kinematic room)")  # fmt: skip
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(out, indent=1) + "\n")


def _near(where: torch.Tensor, near_m: float, near_deg: float) -> torch.Tensor:
    """(B, T+1, 3) poses -> (B, T+1, T+1) bool: each pair within near_m and near_deg."""
    m, deg = _apart(where[:, :, None], where[:, None])
    return within(m, deg, near_m, near_deg)


if __name__ == "__main__":
    main()
