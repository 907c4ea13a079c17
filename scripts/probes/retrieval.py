"""Is φ a place recogniser? Nearest training frame of each validation frame, judged by pose.

    .venv/bin/python scripts/probes/retrieval.py runs/ours-c-n/checkpoints/last.ckpt
    .venv/bin/python scripts/probes/retrieval.py runs/ours-c-n/checkpoints/last.ckpt --control

For every 7th validation frame, the k nearest training frames by unit feature distance: the
share within 0.5 m and 45° of the query's pose, and the median metres apart. A ranking can be
good while absolute distances are not (scripts/probes/stop.py): the `nav` agent's graph uses
the ranking (its closure candidates and localisation), the stop threshold the absolute distance.

Positive control (``--control``): the recorded poses themselves as the features (x, y and the
heading's cos and sin, nearest by Euclidean distance), which must retrieve a frame inside the
region for nearly every query; what φ gets is read against it.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from common import load, parser  # scripts/probes/common.py


def main() -> None:
    ap = parser()
    ap.add_argument("--control", action="store_true", help="positive control: poses as features")
    args = ap.parse_args()
    system, dm = load(args)

    def features(loader: torch.utils.data.DataLoader) -> tuple[torch.Tensor, torch.Tensor]:
        feats, poses = [], []
        with torch.no_grad():
            for b in loader:
                pose = b.pose.flatten(0, 1)
                if args.control:  # the answer key as the code: (N, 4) x, y, cos, sin
                    yaw = pose[:, 2:]
                    feats.append(torch.cat([pose[:, :2], 0.5 * yaw.cos(), 0.5 * yaw.sin()], 1))
                else:
                    feats.append(F.normalize(system.encode(b.obs.flatten(0, 1)).float(), dim=-1))
                poses.append(pose)
        return torch.cat(feats), torch.cat(poses)

    train_x, train_p = features(dm.train_dataloader())
    val_x, val_p = features(dm.val_dataloader())
    query = torch.arange(0, len(val_x), 7)
    sim = (
        -torch.cdist(val_x[query], train_x) if args.control else val_x[query] @ train_x.T
    )  # (Q, N)
    print(f"{len(query)} validation queries against {len(train_x)} training frames")
    for k in (1, 5):
        top = sim.topk(k, dim=1).indices  # (Q, k)
        metres = (val_p[query, None, :2] - train_p[top, :2]).norm(dim=-1)
        turn = val_p[query, None, 2] - train_p[top, 2]
        degrees = torch.rad2deg(torch.atan2(turn.sin(), turn.cos()).abs())
        ok = (metres < 0.5) & (degrees < 45)
        print(
            f"top {k}: {ok.float().mean():.3f} of the retrieved within 0.5 m and 45°, "
            f"{ok.any(1).float().mean():.3f} of queries with one; median {metres.median():.2f} m"
        )


if __name__ == "__main__":
    main()
