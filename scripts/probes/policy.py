"""Does a policy use the goal? Train a fresh LSTM policy on the frozen φ of a checkpoint.

    python scripts/probes/policy.py runs/ours-c-n/checkpoints/last.ckpt --epochs 15
    python scripts/probes/policy.py runs/ours-c-n/checkpoints/last.ckpt --epochs 3 --no-goal
    python scripts/probes/policy.py runs/ours-c-n/checkpoints/last.ckpt --epochs 8 --mlp
    python scripts/probes/policy.py runs/ours-c-n/checkpoints/last.ckpt --epochs 8 --no-prev
    python scripts/probes/policy.py runs/ours-c-n/checkpoints/last.ckpt --epochs 8 --last-only
    python scripts/probes/policy.py runs/ours-c-n/checkpoints/last.ckpt --epochs 8 --next-frame

Prints validation accuracy per epoch, overall and for the last steps of the window (the last
column is the step whose goal is the next frame). Compare with ``--no-goal`` (goal zeroed) and
with P(a_t = a_{t-1}) in the data. ``--mlp`` puts an MLP over [φ, φ_goal, φ_goal − φ] before
the LSTM, so that comparing the view with the goal is one layer away. ``--no-prev`` never feeds
the previous action (no copy shortcut). ``--last-only`` is the positive control: it trains and
scores only the window's last step, whose goal is the next frame, which is the inverse model's
task; the inverse model's accuracy on the same pairs is printed beside it. A policy that cannot
approach it there is at fault by design, not φ. But it sees a twentieth of the inverse model's
pairs (one step a window), so ``--next-frame`` gives it the inverse model's data: every step's
goal is that step's next frame (h = 1 at every step), and the inverse model is scored on the
same pairs. Each epoch also prints NLL, and accuracy and NLL
on the switch steps (a_t ≠ a_{t−1}), where copying scores 0.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from common import load, parser  # scripts/probes/common.py
from torch import Tensor, nn

from vaimitate.learn.goal_use import switch_mask
from vaimitate.models import Policy, init_weights
from vaimitate.models.policy import prev_action_one_hot


class MLPPolicy(nn.Module):
    """ReLU(Linear([φ, φ_goal, φ_goal − φ])) -> LSTM(D) with one-hot(a_{t-1}) -> 4 logits."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.pre = nn.Sequential(nn.Linear(3 * dim, dim), nn.ReLU())
        self.lstm = nn.LSTM(dim + 4, dim, batch_first=True)
        self.out = nn.Linear(dim, 4)

    def forward(self, phi: Tensor, goal: Tensor, prev: Tensor) -> tuple[Tensor, None]:
        """phi: (B, T, D), goal: (B, D), prev: (B, T) -> logits (B, T, 4)."""
        if goal.dim() == 2:  # one goal per window, or (B, T, D): one a step (--next-frame)
            goal = goal[:, None].expand(-1, phi.shape[1], -1)
        x = self.pre(torch.cat([phi, goal, goal - phi], dim=-1))
        out, _ = self.lstm(torch.cat([x, prev_action_one_hot(prev)], dim=-1))
        return self.out(out), None


def main() -> None:
    ap = parser()
    ap.add_argument("--epochs", type=int, default=15)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--no-goal", action="store_true")
    ap.add_argument("--mlp", action="store_true", help="MLP over [φ, goal, goal − φ] first")
    ap.add_argument("--no-prev", action="store_true", help="never feed the previous action")
    ap.add_argument("--last-only", action="store_true", help="positive control: last step only")
    ap.add_argument(
        "--next-frame", action="store_true", help="positive control: every goal the next frame"
    )
    args = ap.parse_args()
    torch.manual_seed(0)
    system, dm = load(args)

    def features(loader: torch.utils.data.DataLoader) -> list[tuple[torch.Tensor, ...]]:
        out = []
        with torch.no_grad():
            for b in loader:
                phi = system.encode(b.obs.flatten(0, 1)).unflatten(0, b.obs.shape[:2])
                goal = torch.zeros_like(phi[:, -1]) if args.no_goal else phi[:, -1]
                prev, action, obs = b.prev_action, b.action, phi[:, :-1]
                if args.last_only:  # (B, 1, ...): the step whose goal is the next frame
                    obs, prev, action = obs[:, -1:], prev[:, -1:], action[:, -1:]
                if args.next_frame:  # (B, T, D): each step's goal is its next frame
                    goal = phi[:, 1:]
                if args.no_prev:
                    prev = torch.full_like(prev, -1)
                out.append((obs, goal, prev, action, b.prev_action[:, -obs.shape[1] :]))
        return out

    train, val = features(dm.train_dataloader()), features(dm.val_dataloader())
    with torch.no_grad():  # the reference: the inverse model on the (view, next frame) pairs
        if args.next_frame:  # every step's
            inv = torch.cat(
                [(system.inverse(p, g).argmax(-1) == a).flatten() for p, g, _, a, _ in val]
            )
        else:  # the last step's
            inv = torch.cat(
                [system.inverse(p[:, -1], g).argmax(-1) == a[:, -1] for p, g, _, a, _ in val]
            )
    print(f"inverse model on the (view, next frame) pairs scored: {inv.float().mean():.3f}")
    policy = MLPPolicy(system.cfg.dim) if args.mlp else Policy(system.cfg.dim)
    init_weights(policy)
    opt = torch.optim.Adam(policy.parameters(), lr=args.lr)
    for epoch in range(args.epochs):
        for phi, goal, prev, action, _ in train:
            logits, _ = policy(phi, goal, prev)
            loss = F.cross_entropy(logits.flatten(0, 1), action.flatten())
            opt.zero_grad()
            loss.backward()
            opt.step()
        with torch.no_grad():
            logits = [policy(p, g, pr)[0] for p, g, pr, _, _ in val]
        action = torch.cat([a for _, _, _, a, _ in val])  # (N, T')
        true_prev = torch.cat([tp for *_, tp in val])
        logits = torch.cat(logits)  # (N, T', 4)
        hits = logits.argmax(-1) == action
        nll = F.cross_entropy(logits.flatten(0, 1), action.flatten(), reduction="none")
        sw = switch_mask(action, true_prev).flatten()
        per_step = hits.float().mean(0)  # (T',)
        print(
            f"epoch {epoch}: val acc {hits.float().mean():.3f}, NLL {nll.mean():.3f}, "
            f"switch acc {hits.flatten()[sw].float().mean():.3f} NLL {nll[sw].mean():.3f} "
            f"({int(sw.sum())} steps), last 5 steps {per_step[-5:].numpy().round(2)}"
        )


if __name__ == "__main__":
    main()
