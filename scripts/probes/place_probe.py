"""Does a representation say *where* a view is, and where the goal lies from here?

    .venv/bin/python scripts/probes/place_probe.py runs/px-ours-s0/checkpoints/last.ckpt \
        --data data/exploration --out results/probes/place-s0.json
    .venv/bin/python scripts/probes/place_probe.py runs/nav-zsi-s0/checkpoints/last.ckpt \
        --data data/exploration --out results/probes/place-zsi-s0.json --arms phi

A policy on φ, even one given labels that point the way, gets little more right than one blind
to the goal (docs/policy-ablation.md). Two readings fit that: φ does not tell places apart, or
it tells them apart but does not say how two places lie to each other, which is what a
memoryless policy needs to pick a turn. This probe measures both on frozen
features of the checkpoint, with the recorded poses as the answer key (a probe's diagnosis:
no agent reads a pose):

1. **Retrieval** (place identity): for every 7th validation-segment frame, the nearest
   training-segment frame by cosine similarity; the share within 0.5 m and 45° of it (the
   evaluation's success region) and the median metres apart.
2. **Relative place** (how two places lie): an MLP (two ELU layers of 512 on [a, b, b − a];
   3,000 steps of 256 pairs)
   regresses the goal frame b's position in frame a's body frame (x ahead, y left) from the two
   features, on random pairs of training-segment frames under ``--max-m`` apart; scored on pairs
   of validation-segment frames: the median position error, and the share of pairs more than
   0.5 m apart whose predicted bearing is within 45° of the true one (what picks the turn).

Arms: ``phi`` (the checkpoint's φ), ``emb`` (the reach stage's pixel embeddings, which the nav
stack localises by), ``pixels`` (the grey frames as 21×21 means of 2×2, standardised).
Controls of the relative-place MLP: ``view-only-ARM`` for each arm (the goal's features
zeroed: what the view alone says, e.g. "the room lies ahead"),
and ``pose`` (the recorded poses of both frames as x, y, cos, sin: the positive control, how
much the MLP can learn when both places are known). A bearing guessed at random is within 45°
a quarter of the time.

Writes OUT (json) and prints a table; deterministic for a seed. The figures and their reading:
docs/policy-ablation.md, "Place or way?".
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch
from common import load, parser  # scripts/probes/common.py
from torch import nn

from vaimitate.data.frames import MemoryFrames

NEAR_M, NEAR_DEG = 0.5, 45.0
ARMS = ("phi", "emb", "pixels")


def pixel_features(frames: np.ndarray) -> np.ndarray:
    """(F, 42, 42) uint8 -> (F, 441) float32: 2x2 means, standardised per pixel. The full frame
    made the pixel arm's MLP 16 times dearer."""
    grey = frames.astype(np.float32).reshape(len(frames), 21, 2, 21, 2).mean((2, 4))
    grey = grey.reshape(len(frames), -1)
    return (grey - grey.mean(0)) / (grey.std(0) + 1e-6)


def unit(x: np.ndarray) -> torch.Tensor:
    """(N, D) -> (N, D) float32 rows of unit length."""
    t = torch.from_numpy(np.asarray(x, np.float32))
    return t / t.norm(dim=1, keepdim=True).clamp_min(1e-12)


def retrieval(x: torch.Tensor, pose: np.ndarray, train: np.ndarray, query: np.ndarray) -> dict:
    """x: (F, D) unit features; train, query: frame indices -> the nearest training frame of each
    query: share within NEAR_M and NEAR_DEG, median metres apart."""
    hits, metres = [], []
    bank = x[train]  # (N, D)
    for lo in range(0, len(query), 512):
        q = query[lo : lo + 512]
        best = train[(x[q] @ bank.T).argmax(1).numpy()]  # (Q,)
        d = np.linalg.norm(pose[q, :2] - pose[best, :2], axis=1)
        turn = np.rad2deg(np.abs(np.angle(np.exp(1j * (pose[q, 2] - pose[best, 2])))))
        hits.append((d < NEAR_M) & (turn < NEAR_DEG))
        metres.append(d)
    hit, m = np.concatenate(hits), np.concatenate(metres)
    return {"within": round(float(hit.mean()), 3), "median_m": round(float(np.median(m)), 3)}


def pairs(
    pose: np.ndarray, frames: np.ndarray, n: int, max_m: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n random (a, b) frame pairs under max_m apart -> a, b (n,) and (n, 2) b's position in a's
    body frame (x ahead, y left)."""
    a_out, b_out = [], []
    while sum(map(len, a_out)) < n:
        a, b = rng.choice(frames, 4 * n), rng.choice(frames, 4 * n)
        ok = (a != b) & (np.linalg.norm(pose[a, :2] - pose[b, :2], axis=1) < max_m)
        a_out.append(a[ok])
        b_out.append(b[ok])
    a, b = np.concatenate(a_out)[:n], np.concatenate(b_out)[:n]
    d = pose[b, :2] - pose[a, :2]
    c, s = np.cos(pose[a, 2]), np.sin(pose[a, 2])
    rel = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], 1)
    return a, b, rel.astype(np.float32)


class PairNet(nn.Module):
    """[a, b, b − a] (B, 3D) -> two ELU layers of ``width`` -> (B, 2) b's offset from a."""

    def __init__(self, dim: int, width: int = 512) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(3 * dim, width), nn.ELU(), nn.Linear(width, width), nn.ELU(),
            nn.Linear(width, 2),
        )  # fmt: skip

    def forward(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        """a, b: (B, D) -> (B, 2)."""
        return self.net(torch.cat([a, b, b - a], -1))


def relative_place(
    x: torch.Tensor,
    train: tuple[np.ndarray, np.ndarray, np.ndarray],
    val: tuple[np.ndarray, np.ndarray, np.ndarray],
    steps: int,
    seed: int,
    blind_goal: bool = False,
    batch: int = 256,
) -> dict:
    """Train PairNet on ``train`` pairs of rows of x (B's row zeroed if ``blind_goal``) and score
    it on ``val``: median error (m), and the share of pairs over NEAR_M apart whose predicted
    bearing is within 45° of the true one."""
    torch.manual_seed(seed)
    net = PairNet(x.shape[1])
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    a, b, rel = (torch.from_numpy(v) for v in train)
    gen = torch.Generator().manual_seed(seed)
    for _ in range(steps):
        i = torch.randint(len(a), (batch,), generator=gen)
        xb = torch.zeros_like(x[b[i]]) if blind_goal else x[b[i]]
        loss = (net(x[a[i]], xb) - rel[i]).norm(dim=1).mean()  # metres: robust to far pairs
        opt.zero_grad()
        loss.backward()
        opt.step()
    va, vb, vrel = val
    with torch.no_grad():
        xb = torch.zeros_like(x[vb]) if blind_goal else x[vb]
        pred = net(x[va], xb).numpy()
    err = np.linalg.norm(pred - vrel, axis=1)
    far = np.linalg.norm(vrel, axis=1) > NEAR_M
    turn = np.arctan2(pred[far, 1], pred[far, 0]) - np.arctan2(vrel[far, 1], vrel[far, 0])
    bearing = np.rad2deg(np.abs(np.angle(np.exp(1j * turn)))) < 45.0
    return {
        "median_err_m": round(float(np.median(err)), 3),
        "bearing_45": round(float(bearing.mean()), 3),
        "val_pairs": int(len(err)),
        "val_pairs_far": int(far.sum()),
    }


def main() -> None:
    ap = parser()
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--pairs", type=int, default=200_000, help="training pairs")
    ap.add_argument("--val-pairs", type=int, default=20_000)
    ap.add_argument("--steps", type=int, default=3000, help="MLP steps of 256 pairs")
    ap.add_argument("--max-m", type=float, default=3.0, help="pairs under this far apart")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--arms",
        default=",".join(ARMS),
        help="comma-separated; a checkpoint whose reach stage reads φ has no embeddings of its own",
    )
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    system, dm = load(args)
    cat = dm.cat
    if system.reach_heads is None:
        raise SystemExit(f"{args.checkpoint} has no reach stage: run `vaimitate fit --stage reach`")
    from vaimitate.learn.reach import encode_frames
    from vaimitate.learn.reach_stage import embed, reads_rgb, stage_frames

    cache = args.data / ".cache"
    frames = MemoryFrames(cat, cache).array
    phi = encode_frames(system, frames)  # (F, D) φ of every frame
    encoder = system.reach_heads.encoder
    if encoder is None:  # heads on φ: their features are φ/‖φ‖
        emb = phi / np.maximum(np.linalg.norm(phi, axis=1, keepdims=True), 1e-12)
    else:  # the reach stage's pixel embeddings, as the nav stack reads them
        emb = embed(
            encoder, stage_frames(cat, cache, "rgb") if reads_rgb(system.reach_heads) else frames
        )
    pose = cat.pose.astype(np.float64)
    train_f = np.flatnonzero(np.isin(cat.segment, dm.train_seg))
    val_f = np.flatnonzero(np.isin(cat.segment, dm.val_seg))
    query = val_f[::7]
    train_p = pairs(pose, train_f, args.pairs, args.max_m, rng)
    val_p = pairs(pose, val_f, args.val_pairs, args.max_m, rng)
    arms = args.arms.split(",")
    if unknown := set(arms) - set(ARMS):
        raise SystemExit(f"unknown arms {sorted(unknown)} (valid: {', '.join(ARMS)})")
    feats = {"phi": lambda: torch.from_numpy(phi), "emb": lambda: torch.from_numpy(emb)}
    feats["pixels"] = lambda: pixel_features(frames)
    out: dict = {
        "checkpoint": str(args.checkpoint),
        "args": {k: str(v) for k, v in vars(args).items()},
    }
    for name in (a for a in ARMS if a in arms):
        t0 = time.time()
        x = feats[name]()  # the frames only if asked for: 0.5 GB as floats
        u = unit(x)
        row = {"retrieval": retrieval(u, pose, train_f, query)}
        xt = torch.as_tensor(x, dtype=torch.float32)
        xt = (xt - xt.mean(0)) / (xt.std(0) + 1e-6)  # every arm's MLP input standardised
        row["relative"] = relative_place(xt, train_p, val_p, args.steps, args.seed)
        # the arm's goal-blind control: what its view alone says
        blind = relative_place(xt, train_p, val_p, args.steps, args.seed, blind_goal=True)
        out[f"view-only-{name}"] = {"relative": blind}
        row["seconds"] = round(time.time() - t0, 1)
        out[name] = row
        print(name, row, flush=True)
    p = np.concatenate([pose[:, :2], np.cos(pose[:, 2:]), np.sin(pose[:, 2:])], 1)
    xt = torch.from_numpy(p.astype(np.float32))
    out["pose"] = {"relative": relative_place(xt, train_p, val_p, args.steps, args.seed)}
    for name in (*(f"view-only-{a}" for a in ARMS), "pose"):
        if name in out:
            print(name, out[name])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1))
    print(f"{len(query)} retrieval queries, {len(train_f)} training frames; wrote {args.out}")


if __name__ == "__main__":
    main()
