"""Map-labelled hard pairs probe: does the reach head rank the goal's nodes better once it has
been shown look-alikes that the exploration's metric map puts apart?

    .venv/bin/python scripts/probes/map_negatives.py runs/px-ours-s0/checkpoints/last.ckpt \
        --n 500 --seed 0 > results/probes/map-negatives-s0.txt
    .venv/bin/python scripts/probes/map_negatives.py runs/px-ours-s0/checkpoints/last.ckpt \
        --n 200 --seed 1 --at-frames      # the positive control

The head learned "the same place" from pairs a few actions apart in one segment; it never saw
two views of *different* segments that show one place, nor two that look alike but stand
0.5-1.5 m apart (the gap labels call every other-segment pair far, at random). Round 20 found
the stack's failures on goals whose nodes lie 0.4-0.8 m beside the goal. The metric map
(navigate/posegraph.py: the recorded moves placed by the vetted loop closures; no pose read)
labels such pairs for free. This probe mines them by feature similarity, as the goal's
candidates are found (each anchor frame's ``--mine`` nearest frames in the heads' embedding):
- "same place": the map puts them within ``--near-m`` and ``--near-deg`` (bin 0);
- "beside": ``--far-m``-1.5 m apart with headings within 45° (bin 3, far).
It fine-tunes a copy of the checkpoint's reach head (the encoder stays frozen; ``--steps``
batches, each half the reach stage's own pairs, learn/reach.py ``reach_pairs``, so the head keeps
what it knew, and half mined pairs) and ranks the goal's ``goal_candidates`` by the agent's rule
(navigate/goal.py) with the old and the new head, on the same graph. Per head: "first in" (the
best node in the success region), "any of 5 in", "all 5 in", and "place > 0.5 m" (the median of
the five on the map, in the room by a rigid fit of the map part to its frames' recorded poses,
as scripts/probes/goal_place.py; diagnosis only). Goals are random free poses none within 0.5 m
of a reported start or goal. The held-out pairs' calibration (the fit's validation segments)
is printed for both heads. Positive control: ``--at-frames`` (goals at recorded frames' poses).
"""

from __future__ import annotations

import copy
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from vaimitate.config import EvalConfig, NavConfig
from vaimitate.data.datamodule import segment_spans, split_segments
from vaimitate.learn.odometry import relative
from vaimitate.learn.reach import Frames, reach_pairs
from vaimitate.learn.reach_stage import load_heads
from vaimitate.navigate.goal import attach_goal
from vaimitate.navigate.scores import HeadScore
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from goal_nodes import draw_goals, goal_kind, goal_parser, goal_view, probe_agent  # noqa: E402
from goal_place import map_fits, order_counts, print_counts  # noqa: E402

NEAR, FAR = 0, 3
"""the head's bins a mined pair is labelled with"""


def mine(u: np.ndarray, pose, part, anchors, k: int, args) -> tuple[np.ndarray, np.ndarray]:
    """anchors: (A,) frames -> (n, 2) mined pairs and (n,) labels (NEAR or FAR): each anchor's
    k nearest frames in the embedding, labelled by the map where it is sure."""
    sim = torch.from_numpy(u[anchors]) @ torch.from_numpy(u).T  # (A, F)
    nn = sim.topk(k + 1, dim=1).indices[:, 1:].numpy()  # the frame itself is first
    pairs = np.stack([np.repeat(anchors, k), nn.reshape(-1)], 1)
    pairs = pairs[part[pairs[:, 0]] == part[pairs[:, 1]]]
    m, deg = relative(pose, pairs)  # on the map's poses: no pose is read
    near = (m <= args.near_m) & (deg <= args.near_deg)
    far = (m >= args.far_m) & (m <= 1.5) & (deg <= 45.0)
    keep = (near | far) if args.mined == "both" else far
    return pairs[keep], np.where(near[keep], NEAR, FAR)


def fine_tune(heads, u: np.ndarray, spans, pose, part, args, cfg) -> tuple:
    """A copy of ``heads`` with its reach head trained ``args.steps`` more batches -> (heads,
    the mined pairs' label counts)."""
    new = copy.deepcopy(heads)
    rng = np.random.default_rng([args.seed, 0x3A9])
    frames = Frames(spans, len(u))
    opt = torch.optim.Adam(new.reach.parameters(), lr=args.lr)
    ut = torch.from_numpy(u)
    seen = np.zeros(2, int)
    big = np.flatnonzero(part == np.bincount(part).argmax())
    for _ in range(args.steps):
        pairs, bins, w = reach_pairs(frames, args.batch // 2, cfg, rng)
        mp, ml = mine(u, pose, part, rng.choice(big, args.batch // 16), 32, args)
        seen += [int((ml == NEAR).sum()), int((ml == FAR).sum())]
        both = np.concatenate([pairs, mp])
        label = torch.from_numpy(np.r_[bins, ml])
        weight = torch.from_numpy(np.r_[w, np.ones(len(mp), np.float32)])
        logits = new.reach(ut[both[:, 0]], ut[both[:, 1]])
        loss = (F.cross_entropy(logits, label, reduction="none") * weight).sum() / weight.sum()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    return new.eval(), seen


def main() -> None:
    ap = goal_parser(__doc__)
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--batch", type=int, default=512)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--near-m", type=float, default=0.2)
    ap.add_argument("--near-deg", type=float, default=20.0)
    ap.add_argument("--far-m", type=float, default=0.5)
    ap.add_argument("--mined", choices=("both", "beside"), default="both")
    args = ap.parse_args()
    cfg, ecfg = NavConfig(), EvalConfig()
    system, agent, _, cat, truth = probe_agent(args.checkpoint, cfg)
    pose, part, u = agent.map_pose, agent.map_part, agent.u
    heads = agent.scorer.heads
    rcfg = load_heads(torch.load(args.checkpoint, map_location="cpu", weights_only=False),
                      system.cfg.dim)[1]  # fmt: skip
    spans = segment_spans(cat)
    train, _ = split_segments(len(spans), system.cfg.val_fraction, system.cfg.seed)
    start = time.perf_counter()
    new, seen = fine_tune(heads, u, spans[train], pose, part, args, rcfg)
    took = time.perf_counter() - start
    scorers = {
        "the checkpoint's head": agent.scorer,
        "fine-tuned on mined pairs": HeadScore(system, new),
    }
    fits = map_fits(pose, part, truth)
    counts: dict[str, np.ndarray] = {}
    with world_from_description(system.env) as world:
        goals = draw_goals(world, args, truth)
        for goal in goals:
            ug = goal_view(agent, world, goal)
            g = np.asarray(goal, np.float64)
            for name, sc in scorers.items():
                nodes = np.asarray(attach_goal(sc, u, agent.memory, ug, cfg))
                row = order_counts(nodes, truth, g, pose, part, fits, ecfg)
                counts[name] = counts.get(name, 0) + row
    n = len(goals)
    kind = goal_kind(args)
    print(f"{args.checkpoint}: {n} goals at {kind}, seed {args.seed}; fine-tune {args.steps} "
          f"steps of {args.batch} pairs in {took:.0f} s, mined {seen[0]} same-place and "
          f"{seen[1]} beside pairs")  # fmt: skip
    print_counts("head", 28, counts, n)


if __name__ == "__main__":
    main()
