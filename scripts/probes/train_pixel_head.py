"""Probe: a reachability head trained on pixels (a CNN pair comparator), against the φ head.

    .venv/bin/python scripts/probes/train_pixel_head.py runs/nav-ours-s0/checkpoints/last.ckpt \
        --init phi --out results/pixel-head/phi.pt

The φ head (learn/reach.py) reads frozen unit features. This trains the same gap-bin
classifier (same pairs, same labels, same training segments: ``reach_pairs``) end to end from
the 42×42 frames, through a siamese encoder:

- ``--init phi``: the checkpoint's own encoder φ(s) = f(s, no-op), fine-tuned (the view-action
  representation as pre-training);
- ``--init scratch``: a fresh ``PixelEncoder`` (models/reach.py; no representation learning).

``reach.encoder=pixels`` (learn/reach_stage.py) is the scratch arm made part of ``fit``.

It prints the held-out AUC of P(same place) for "within 0.5 m and 45°" (the reach stage's
``auc_near_vs_region``, same pairs), for the trained head and for the checkpoint's φ head
(positive control: it must match the checkpoint's summary). scripts/probes/comparators.py
``--pixel-head`` then scores it on the dev trials' views.
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from vaimitate.config import ReachConfig, from_dict
from vaimitate.data.datamodule import segment_spans, split_segments
from vaimitate.data.frames import MemoryFrames, load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.reach import Frames, _auc, reach_pairs
from vaimitate.models.reach import PixelEncoder, ReachHead


class Phi(nn.Module):
    """The checkpoint's φ encoder, trainable."""

    def __init__(self, system: nn.Module) -> None:
        super().__init__()
        self.system = copy.deepcopy(system)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.system.encode(obs)


class PixelHead(nn.Module):
    """Siamese encoder + the gap-bin MLP on unit embeddings (the φ head's shape)."""

    def __init__(self, encoder: nn.Module, dim: int, hidden: int) -> None:
        super().__init__()
        self.encoder, self.head = encoder, ReachHead(dim, hidden)

    def embed(self, obs: torch.Tensor) -> torch.Tensor:
        """(N, 42, 42) uint8 -> (N, D) unit embeddings."""
        return F.normalize(self.encoder(obs[:, None]).float(), dim=-1)

    def forward(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return self.head(self.embed(a), self.embed(b))

    @torch.no_grad()
    def score(self, views: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """views: (N, 42, 42), goal: (42, 42) uint8 -> (N,) P(same place)."""
        v = self.embed(torch.from_numpy(np.ascontiguousarray(views)))
        g = self.embed(torch.from_numpy(np.ascontiguousarray(goal))[None]).expand_as(v)
        return self.head(v, g).softmax(-1)[:, 0].numpy()


def load_pixel_head(path: Path) -> PixelHead:
    blob = torch.load(path, map_location="cpu", weights_only=False)
    system = load_system(Path(blob["checkpoint"]))
    enc = Phi(system) if blob["init"] == "phi" else PixelEncoder(blob["dim"])
    model = PixelHead(enc, blob["dim"], blob["hidden"])
    model.load_state_dict(blob["state_dict"])
    return model.eval()


@torch.no_grad()
def held_out_auc(model, frames, cat, spans, cfg, seed, n=20000) -> float:
    """AUC of P(same place) for 'within 0.5 m and 45°' on held-out pairs (reach.calibration's)."""
    rng = np.random.default_rng([seed, 0xCA1])
    fr = Frames(spans, len(frames))
    pairs = np.concatenate([fr.ahead(n // 2, 0, cfg.max_gap, rng), fr.across(n, rng)])
    pairs = pairs[: n + n // 2]
    p = np.concatenate(
        [
            model(
                torch.from_numpy(frames[pairs[lo : lo + 1024, 0]]),
                torch.from_numpy(frames[pairs[lo : lo + 1024, 1]]),
            )
            .softmax(-1)[:, 0]
            .numpy()
            for lo in range(0, len(pairs), 1024)
        ]
    )
    a, b = cat.pose[pairs[:, 0]].astype(np.float64), cat.pose[pairs[:, 1]].astype(np.float64)
    m = np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1])
    deg = np.abs(np.degrees((a[:, 2] - b[:, 2] + np.pi) % (2 * np.pi) - np.pi))
    return float(_auc(p, (m <= 0.5) & (deg <= 45)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    ap.add_argument("--init", choices=("phi", "scratch"), default="phi")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    system = load_system(args.checkpoint).eval()
    blob = torch.load(args.checkpoint, map_location="cpu", weights_only=False)["reach"]
    cfg = from_dict(ReachConfig, blob["cfg"])
    seed = int(system.cfg.seed)
    cat = load_catalog(args.data)
    frames = MemoryFrames(cat, args.data / ".cache").array
    spans = segment_spans(cat)
    train, val = split_segments(len(spans), system.cfg.val_fraction, seed)
    dim = int(system.cfg.dim)

    class Wrap(nn.Module):  # the φ head as a PixelHead, for the positive control
        def __init__(self):
            super().__init__()
            self.enc, self.head = Phi(system), system.reach_heads.reach

        def forward(self, a, b):
            ea = F.normalize(self.enc(a[:, None]).float(), dim=-1)
            eb = F.normalize(self.enc(b[:, None]).float(), dim=-1)
            return self.head(ea, eb)

    base = held_out_auc(Wrap().eval(), frames, cat, spans[val], cfg, seed)
    summary = blob["report"].get("auc_near_vs_region")
    print(f"φ head held-out AUC {base:.4f} (checkpoint summary: {summary})")
    torch.manual_seed(seed)
    enc = Phi(system) if args.init == "phi" else PixelEncoder(dim)
    model = PixelHead(enc, dim, cfg.hidden).train()
    if args.init == "phi":  # start from the φ head too: the fine-tune begins where the stage ends
        model.head.load_state_dict(system.reach_heads.reach.state_dict())
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)
    rng = np.random.default_rng([seed, 0x91C])
    fr = Frames(spans[train], len(frames))
    start = time.perf_counter()
    for step in range(args.steps):
        pairs, bins, weight = reach_pairs(fr, args.batch, cfg, rng)
        bins = torch.from_numpy(bins)
        logits = model(torch.from_numpy(frames[pairs[:, 0]]), torch.from_numpy(frames[pairs[:, 1]]))
        w = torch.from_numpy(weight)
        loss = (F.cross_entropy(logits, bins, reduction="none") * w).sum() / w.sum()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if step % 250 == 0 or step == args.steps - 1:
            took = time.perf_counter() - start
            print(f"step {step} loss {loss.item():.4f} {took:.0f}s", flush=True)
    model.eval()
    auc = held_out_auc(model, frames, cat, spans[val], cfg, seed)
    print(f"{args.init} pixel head held-out AUC {auc:.4f} (φ head {base:.4f})")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(
        {
            "checkpoint": str(args.checkpoint.resolve()),
            "init": args.init,
            "dim": dim,
            "hidden": cfg.hidden,
            "state_dict": model.state_dict(),
            "auc": auc,
        },
        args.out,
    )


if __name__ == "__main__":
    main()
