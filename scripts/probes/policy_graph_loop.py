"""policy_graph.py's policy in closed loop, with the nav stack's stop (issue 8).

    python scripts/probes/policy_graph_loop.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/probes/policy-graph-s0/net-map-emb-wide-natural-8000.pt --episodes near dev \
        --out results/probes/policy-graph-s0/loop-emb-wide

The agent reads the features its net was trained on (φ for the ``phi`` arms, the reach
stage's unit embeddings for ``emb-wide``), takes the net's best movement action toward the
goal view (or samples it, ``--sample``), and stops as the nav stack's heads say: P(the same
place) of the view and the goal at least ``nav.stop_p`` for ``nav.stop_steps`` views in a row
(the stack's defaults, not tuned here). No graph, no map and no pose at test: what it knows of
the room is in the net's weights. Every agent of a comparison gets this same stop, so the
figures compare the policies, not their stops. Writes each file's ``evaluate`` folder
(table.md, trials.json) under ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from policy_graph import WideNet  # scripts/probes/policy_graph.py

from vaimitate.config import EvalConfig, NavConfig
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.reach_stage import embed
from vaimitate.models.policy import MLPPolicy
from vaimitate.navigate.agents import STOP, _tensor
from vaimitate.navigate.evaluate import evaluate
from vaimitate.navigate.macros import LEFT, RIGHT
from vaimitate.navigate.scores import HeadScore

UNDO = {RIGHT: LEFT, LEFT: RIGHT}
"""the turn that undoes each turn"""


class DistilledAgent:
    """A memoryless policy on (view features, goal features) with the heads' stop."""

    def __init__(
        self, system, net: torch.nn.Module, arm: str, sample: bool, turn_back: bool = True
    ) -> None:
        """turn_back False: never the turn that undoes the last action (the agent knows its
        own actions): a memoryless greedy policy otherwise turns left and right at one
        heading for the rest of the trial (31 of 40 near trials "spun in place")."""
        self.name, self.system, self.net, self.arm = f"distilled-{arm}", system, net, arm
        self.turn_back, self.last = turn_back, -1
        self.heads = system.reach_heads
        self.scorer = HeadScore(system, self.heads)
        self.cfg, self.sample = NavConfig(), sample
        self.generator = torch.Generator().manual_seed(0)

    def _feat(self, view: np.ndarray) -> tuple[torch.Tensor, np.ndarray]:
        """-> (1, D) the net's input, (D,) the heads' unit features."""
        u = embed(self.heads.encoder, view[None])[0]
        if self.arm == "emb-wide":
            return torch.from_numpy(u)[None], u
        return self.system.encode(_tensor(view)).float(), u

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        self.x_goal, self.u_goal = self._feat(goal)
        if self.arm == "no-goal":  # as it was trained: the goal zeroed
            self.x_goal = torch.zeros_like(self.x_goal)
        self.run, self.last = 0, -1
        self.generator.manual_seed(int(rng.integers(2**31)))

    def act(self, obs: np.ndarray) -> int:
        x, u = self._feat(obs)
        p = float(self.scorer.near(u[None], self.u_goal[None])[0])
        self.run = self.run + 1 if p >= self.cfg.stop_p else 0
        if self.run >= self.cfg.stop_steps:
            return STOP
        with torch.no_grad():
            if isinstance(self.net, WideNet):
                logits = self.net(x, self.x_goal)
            else:
                logits = self.net(x[:, None], self.x_goal, torch.full((1, 1), -1))[0][:, 0]
        logits = logits[0, :3].clone()  # a movement action: a no-op toward a goal is a stall
        if not self.turn_back and self.last in UNDO:
            logits[UNDO[self.last]] = -torch.inf
        if self.sample:
            self.last = int(torch.multinomial(F.softmax(logits, -1), 1, generator=self.generator))
        else:
            self.last = int(logits.argmax())
        return self.last


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("net", type=Path, help="a net-*.pt that policy_graph.py wrote")
    ap.add_argument("--episodes", nargs="+", default=["near", "dev"])
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--sample", action="store_true", help="sample the action, not the argmax")
    ap.add_argument("--no-turn-back", action="store_true", help="never undo the last turn")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    system = load_system(args.checkpoint)
    saved = torch.load(args.net, map_location="cpu")
    arm, dim = saved["arm"], saved["dim"]
    if arm not in ("phi", "phi-wide", "emb-wide", "no-goal"):
        raise SystemExit(f"arm {arm}: only the feature arms run closed loop here")
    net = WideNet(dim) if arm.endswith("-wide") else MLPPolicy(dim)
    net.load_state_dict(saved["state"])
    net.eval()
    agent = DistilledAgent(system, net, arm, args.sample, not args.no_turn_back)
    for episodes in args.episodes:
        cfg = EvalConfig(episodes=episodes, trials=args.trials)
        out = args.out / episodes
        summary = evaluate([agent], [system], cfg, out, videos=0)
        row = summary["rows"][0]
        lo, hi = row["ci95"]
        print(
            f"{episodes}: {row['successes']}/{row['trials']} [{lo:.2f}, {hi:.2f}], "
            f"stopped {row['stopped']}, reached {row['reached']}, causes {row['causes']}"
        )


if __name__ == "__main__":
    main()
