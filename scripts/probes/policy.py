"""Does a policy use the goal? Train a fresh LSTM policy on the frozen φ of a checkpoint.

    python scripts/probes/policy.py runs/ours-c-n/checkpoints/last.ckpt --epochs 15
    python scripts/probes/policy.py runs/ours-c-n/checkpoints/last.ckpt --epochs 3 --no-goal

Prints validation accuracy per epoch, overall and for the last steps of the window (the last
column is the step whose goal is the next frame). Compare with ``--no-goal`` (goal zeroed) and
with P(a_t = a_{t-1}) in the data.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from common import load, parser  # scripts/probes/common.py

from vaimitate.models import Policy, init_weights


def main() -> None:
    ap = parser()
    ap.add_argument("--epochs", type=int, default=15)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--no-goal", action="store_true")
    args = ap.parse_args()
    torch.manual_seed(0)
    system, dm = load(args)

    def features(loader: torch.utils.data.DataLoader) -> list[tuple[torch.Tensor, ...]]:
        out = []
        with torch.no_grad():
            for b in loader:
                phi = system.encode(b.obs.flatten(0, 1)).unflatten(0, b.obs.shape[:2])
                goal = torch.zeros_like(phi[:, -1]) if args.no_goal else phi[:, -1]
                out.append((phi[:, :-1], goal, b.prev_action, b.action))
        return out

    train, val = features(dm.train_dataloader()), features(dm.val_dataloader())
    policy = Policy(system.cfg.dim)
    init_weights(policy)
    opt = torch.optim.Adam(policy.parameters(), lr=args.lr)
    for epoch in range(args.epochs):
        for phi, goal, prev, action in train:
            logits, _ = policy(phi, goal, prev)
            loss = F.cross_entropy(logits.flatten(0, 1), action.flatten())
            opt.zero_grad()
            loss.backward()
            opt.step()
        with torch.no_grad():
            hits = torch.cat([policy(p, g, pr)[0].argmax(-1) == a for p, g, pr, a in val])
        per_step = hits.float().mean(0)  # (T,)
        print(f"epoch {epoch}: val acc {hits.float().mean():.3f}, "
              f"last 5 steps {per_step[-5:].numpy().round(2)}")


if __name__ == "__main__":
    main()
