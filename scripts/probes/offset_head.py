"""Probe: a metric offset head (view, goal) -> the goal's pose in the view's frame, for the stop.

    .venv/bin/python scripts/probes/offset_head.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/px-dev6/stop_p_1.0 --out results/offset-head/s0.pt

Round 3 and 4 found the nav stack's early stops are views 0.5–1 m beside the goal that the
reach head scores as "the same place" (it is a siamese comparator trained on gap bins, and its
embeddings are built to ignore small offsets). This asks whether an *early-fusion* CNN (both
frames stacked as channels, so it can read the shift and scale between them, as visual odometry
does) regresses the offset well enough to tell those views from the region.

- Labels are odometry (learn/odometry.py): the integrated actions of one segment, the agent's
  own knowledge of how it moved. Pairs are of one training segment (the fit's split), up to
  ``--max-gap`` actions apart in either order, kept when within ``--max-m`` and ``--max-deg``.
- Outputs: (dx, dy) of the goal in the view's frame (x ahead, y left, m), (sin, cos) of the
  heading difference, and a logit for "inside the success region" (0.5 m and 45°).
- Held out (the fit's validation segments): the regression error and the AUC of the inside
  logit, against odometry and against the recorded poses (the positive control of the labels:
  in the kinematic room they agree).
- On the stop-disabled dev run: every view is re-rendered at its pose (comparators.py) and
  scored against the episode's goal view; the agent's own rule (P(same place) >= p within
  ``hops`` of a goal node) is then gated by the offset head, and each rule is scored exactly
  (stop_rule.py: before a stop the agent acts as the stop-less run did). The ungated rule at
  the default must reproduce the run's count (positive control); the oracle is the ceiling.

Pose truth labels the dev views for the score only; the head reads frames.
"""

from __future__ import annotations

import itertools
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from vaimitate.config import EvalConfig
from vaimitate.data.datamodule import segment_spans, split_segments
from vaimitate.data.frames import MemoryFrames, load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.odometry import catalog_odometry
from vaimitate.learn.reach import Frames, _auc
from vaimitate.navigate.diagnosis import pose_error

sys.path.insert(0, str(Path(__file__).parent))
from common import in_frame, nav_run, stop_run_parser  # noqa: E402  scripts/probes/common.py
from comparators import render_run  # noqa: E402  scripts/probes/comparators.py
from stop_rule import auc, inside, outcome  # noqa: E402  scripts/probes/stop_rule.py


class OffsetNet(nn.Module):
    """(N, 2, 42, 42) uint8 [view, goal] -> (N, 5): dx, dy (m), sin, cos of the heading
    difference, inside-region logit. Early fusion: 4 × [conv 3×3 stride 2 + ELU] of 64
    channels (42 -> 21 -> 11 -> 6 -> 3), FC 576 -> 256 + ELU, FC 256 -> 5."""

    def __init__(self) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        for c_in in (2, 64, 64, 64):
            layers += [nn.Conv2d(c_in, 64, 3, 2, 1), nn.ELU()]
        self.net = nn.Sequential(*layers, nn.Flatten(), nn.Linear(576, 256), nn.ELU())
        self.out = nn.Linear(256, 5)

    def forward(self, pair: torch.Tensor) -> torch.Tensor:
        return self.out(self.net(pair.float() / 127.5 - 1.0))


def offset_labels(pose: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """pose: (F, 3) [x, y, yaw]; pairs: (N, 2) (view, goal) -> (N, 4) goal's dx, dy in the
    view's frame, and the heading difference's sin, cos."""
    dx, dy, th = in_frame(pose[pairs[:, 1]], pose[pairs[:, 0]]).T
    return np.stack([dx, dy, np.sin(th), np.cos(th)], 1).astype(np.float32)


def is_inside(lab: np.ndarray, cfg: EvalConfig) -> np.ndarray:
    """(N, 4) labels -> (N,) within the success region."""
    deg = np.degrees(np.abs(np.arctan2(lab[:, 2], lab[:, 3])))
    return (np.hypot(lab[:, 0], lab[:, 1]) <= cfg.success_m + 1e-4) & (
        deg <= cfg.success_deg + 1e-4
    )


def sample(fr: Frames, pose, n, max_gap, max_m, max_deg, rng) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) pairs of one segment (either order) within max_m and max_deg, (n, 4) labels."""
    out, labs = [], []
    while sum(len(o) for o in out) < n:
        p = fr.ahead(4 * n, 0, max_gap, rng)
        flip = rng.random(len(p)) < 0.5
        p[flip] = p[flip][:, ::-1]
        lab = offset_labels(pose, p)
        deg = np.degrees(np.abs(np.arctan2(lab[:, 2], lab[:, 3])))
        keep = (np.hypot(lab[:, 0], lab[:, 1]) <= max_m) & (deg <= max_deg)
        out.append(p[keep])
        labs.append(lab[keep])
    return np.concatenate(out)[:n], np.concatenate(labs)[:n]


def loss_fn(y: torch.Tensor, lab: torch.Tensor, ins: torch.Tensor) -> torch.Tensor:
    """y: (B, 5) outputs, lab: (B, 4), ins: (B,) float -> scalar."""
    reg = F.smooth_l1_loss(y[:, :2], lab[:, :2], beta=0.1) * 4.0  # metres: ~0.1 m matters
    ang = F.smooth_l1_loss(y[:, 2:4], lab[:, 2:4], beta=0.1)
    return reg + ang + F.binary_cross_entropy_with_logits(y[:, 4], ins)


@torch.no_grad()
def predict(model: OffsetNet, views: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """views, goals: (N, 42, 42) uint8 -> (N, 5) outputs (inside as a probability)."""
    out = []
    for lo in range(0, len(views), 1024):
        pair = np.stack([views[lo : lo + 1024], goals[lo : lo + 1024]], 1)
        out.append(model(torch.from_numpy(np.ascontiguousarray(pair))).numpy())
    y = np.concatenate(out)
    y[:, 4] = 1 / (1 + np.exp(-y[:, 4]))
    return y


def train(args, frames, pose, fr: Frames, seed: int) -> OffsetNet:
    torch.manual_seed(seed)
    model = OffsetNet().train()
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)
    rng = np.random.default_rng([seed, 0x0FF])
    cfg, start = EvalConfig(), time.perf_counter()
    for step in range(args.steps):
        p, lab = sample(fr, pose, args.batch, args.max_gap, args.max_m, args.max_deg, rng)
        pair = torch.from_numpy(np.stack([frames[p[:, 0]], frames[p[:, 1]]], 1))
        ins = torch.from_numpy(is_inside(lab, cfg).astype(np.float32))
        loss = loss_fn(model(pair), torch.from_numpy(lab), ins)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if step % 500 == 0 or step == args.steps - 1:
            print(f"step {step} loss {loss.item():.4f} {time.perf_counter() - start:.0f}s")
    return model.eval()


def held_out(model, frames, odo, rec, fr: Frames, args, seed: int) -> None:
    rng = np.random.default_rng([seed, 0x7E5])
    p, lab = sample(fr, odo, 20000, args.max_gap, args.max_m, args.max_deg, rng)
    y = predict(model, frames[p[:, 0]], frames[p[:, 1]])
    cfg = EvalConfig()
    ins, ins_rec = is_inside(lab, cfg), is_inside(offset_labels(rec, p), cfg)
    err = np.hypot(*(y[:, :2] - lab[:, :2]).T)
    dist = np.hypot(lab[:, 0], lab[:, 1])
    band = (dist > 0.5) & (dist <= 1.0)
    print(
        f"held-out pairs {len(p)}: {ins.mean():.2f} inside; odometry = recorded poses on "
        f"{np.mean(ins == ins_rec):.4f} of them (positive control)"
    )
    print(
        f"offset error median {np.median(err):.3f} m (inside {np.median(err[ins]):.3f}, "
        f"0.5-1 m {np.median(err[band]):.3f}); predicting zero: {np.median(dist):.3f} m"
    )
    pdist = np.hypot(y[:, 0], y[:, 1])
    print(
        f"AUC inside: logit {_auc(y[:, 4], ins):.3f}, -predicted distance "
        f"{_auc(-pdist, ins):.3f}; inside vs 0.5-1 m only: logit "
        f"{_auc(y[ins | band, 4], ins[ins | band]):.3f}"
    )


def gated_rules(trials, goals_pose, y) -> list[tuple]:
    """Every rule 'P(same place) >= p within hops' gated by the offset head, scored exactly."""
    cfg = EvalConfig()
    rows = []
    gates = [("none", 0.0)] + [("inside", q) for q in (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)]
    gates += [("dist", r) for r in (0.3, 0.4, 0.5, 0.6, 0.8)]
    for (kind, g), p, hops in itertools.product(gates, (0.2, 0.3, 0.4, 0.5), (10, np.inf)):
        wins = false = 0
        for t, yt in zip(trials, y, strict=True):
            d = t["diagnosis"]
            ok = inside(t, goals_pose[t["episode"]], cfg)
            gp = np.asarray(d["goal_p"], float)[:, 0]
            tg = np.array([np.inf if c is None else c for c in d["view_to_goal"]], float)
            n = min(len(ok), len(gp), len(yt))
            hold = (gp[:n] >= p) & (tg[:n] <= hops)
            if kind == "inside":
                hold &= yt[:n, 4] >= g
            elif kind == "dist":
                hold &= np.hypot(yt[:n, 0], yt[:n, 1]) <= g
            w, f = outcome(hold, ok)
            wins, false = wins + w, false + f
        rows.append((wins, -false, kind, g, p, hops, false))
    return rows


def main() -> None:
    ap = stop_run_parser(__doc__)
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    ap.add_argument("--out", type=Path, required=True, help="the head (trained if absent)")
    ap.add_argument("--steps", type=int, default=6000)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--max-gap", type=int, default=60)
    ap.add_argument("--max-m", type=float, default=2.0)
    ap.add_argument("--max-deg", type=float, default=90.0)
    args = ap.parse_args()
    system = load_system(args.checkpoint)
    seed = int(system.cfg.seed)
    cat = load_catalog(args.data)
    frames = MemoryFrames(cat, args.data / ".cache").array
    spans = segment_spans(cat)
    tr, va = split_segments(len(spans), system.cfg.val_fraction, seed)
    odo = catalog_odometry(cat)
    if args.out.exists():
        model = OffsetNet()
        model.load_state_dict(
            torch.load(args.out, map_location="cpu", weights_only=False)["state_dict"]
        )
        model.eval()
    else:
        model = train(args, frames, odo, Frames(spans[tr], len(frames)), seed)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        torch.save({"state_dict": model.state_dict(), "args": vars(args)}, args.out)
    rec = cat.pose.astype(np.float64)
    held_out(model, frames, odo, rec, Frames(spans[va], len(frames)), args, seed)
    eps, goals_pose, trials = nav_run(args.run, args.episodes)
    views, goal_views = render_run(trials, eps, system.env)
    y = [
        predict(model, v, np.repeat(goal_views[t["episode"]][None], len(v), 0))
        for t, v in zip(trials, views, strict=True)
    ]
    cfg = EvalConfig()
    ins = np.concatenate(
        [
            inside(t, goals_pose[t["episode"]], cfg)[: len(v)]
            for t, v in zip(trials, views, strict=True)
        ]
    )
    yy = np.concatenate(y)
    gp = np.concatenate(
        [
            np.asarray(t["diagnosis"]["goal_p"])[: len(v), 0]
            for t, v in zip(trials, views, strict=True)
        ]
    )
    oracle = sum(int(inside(t, goals_pose[t["episode"]], cfg).any()) for t in trials)
    print(f"dev: {len(trials)} trials, {len(ins)} views, {ins.sum()} inside; oracle {oracle}")
    print(
        f"AUC inside vs outside: P(same place) {auc(ins, gp):.3f}, offset inside "
        f"{auc(ins, yy[:, 4]):.3f}, -offset distance {auc(ins, -np.hypot(yy[:, 0], yy[:, 1])):.3f}"
    )
    sel = gp >= 0.3
    print(
        f"among the {sel.sum()} views with P(same place) >= 0.3: AUC P(same place) "
        f"{auc(ins[sel], gp[sel]):.3f}, offset inside {auc(ins[sel], yy[sel, 4]):.3f}"
    )
    # the head's training domain: pairs within --max-m (pose truth, for the diagnosis only)
    m = np.concatenate(
        [
            pose_error(np.asarray(t["trajectory"], np.float64)[: len(v)], goals_pose[t["episode"]])[
                0
            ]
            for t, v in zip(trials, views, strict=True)
        ]
    )
    dom = sel & (m <= args.max_m)
    print(
        f"... of which {dom.sum()} within {args.max_m} m of the goal: AUC P(same place) "
        f"{auc(ins[dom], gp[dom]):.3f}, offset inside {auc(ins[dom], yy[dom, 4]):.3f}"
    )
    rows = gated_rules(trials, goals_pose, y)
    base = next(r for r in rows if r[2] == "none" and r[4] == 0.4 and r[5] == 10)
    print(f"the agent's rule (P >= 0.4 within 10 hops), ungated: {base[0]} (positive control)")
    rows.sort(key=lambda r: r[:2], reverse=True)
    print("successes false-stops  gate    value    p   hops")
    for w, _, kind, g, p, hops, f in rows[:20]:
        print(f"{w:9d} {f:12d}  {kind:6s} {g:6.2f} {p:4.1f} {hops:5}")


if __name__ == "__main__":
    main()
