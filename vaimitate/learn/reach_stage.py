"""`fit`'s reach stage as a whole: the features the heads read, the heads, their report, and
their place in the checkpoint.

``reach.encoder`` says what the heads read:

- ``features``: the checkpoint's frozen unit features φ/‖φ‖ (the learned representation);
- ``pixels``: the unit embeddings of a ``PixelEncoder`` trained here first, end to end from the
  42×42 frames, on the same gap-bin labels and training segments (``reach_pairs``) through a
  gap-bin head of the heads' shape that is then dropped. This is SPTM's retrieval network. Why:
  on held-out pairs its AUC of P(same place) for the success region was 0.98 against the frozen
  φ head's 0.88, and on the dev trials' views 0.85 against 0.77
  (scripts/probes/train_pixel_head.py, scripts/probes/comparators.py). Fine-tuning φ itself
  reached only 0.89 and 0.78: the dynamics-trained weights are a poor start for places.

Then both heads (learn/reach.py ``train_heads``) are trained on the chosen features, frozen, and
calibrated on the held-out segments.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from vaimitate.config import ConfigError, ReachConfig, from_dict, to_dict
from vaimitate.data.datamodule import segment_spans, split_segments
from vaimitate.data.frames import Catalog, MemoryFrames, rgb_frames
from vaimitate.learn.odometry import catalog_odometry
from vaimitate.learn.reach import (
    Frames,
    calibration,
    check_reach_config,
    reach_pairs,
    train_heads,
    unit_features,
)
from vaimitate.models.reach import PIXEL_ENCODERS, PairHeads, PixelEncoder, ReachHead

RGB_SHAPE = (84, 84, 3)
"""the frames ``reach.encoder=rgb`` reads: the default camera's (config.CameraConfig)"""


def train_encoder(
    frames: np.ndarray,
    spans: np.ndarray,
    cfg: ReachConfig,
    seed: int,
    dim: int,
    odo: np.ndarray | None = None,
) -> tuple[PixelEncoder, list[float]]:
    """frames: (F, 42, 42) uint8 (or, ``reach.encoder=rgb``, (F, 84, 84, 3)); spans: the
    training segments; odo: (F, 3) the frames' odometry (``reach.labels=odometry``) -> (the
    trained encoder, its loss at every step)."""
    rng = np.random.default_rng([seed, 0x91C])
    pool = Frames(spans, len(frames))
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        encoder = PixelEncoder(dim, rgb=cfg.encoder == "rgb")
        head = ReachHead(dim, cfg.hidden)
    opt = torch.optim.Adam([*encoder.parameters(), *head.parameters()], lr=cfg.encoder_lr)
    losses = []
    for _ in range(cfg.encoder_steps):
        pairs, bins, weight = reach_pairs(pool, cfg.encoder_batch, cfg, rng, odo)
        both = torch.from_numpy(frames[pairs.reshape(-1)])  # (2n, 42, 42): one pass for both
        e = F.normalize(encoder(both), dim=-1).view(len(pairs), 2, -1)
        w = torch.from_numpy(weight)
        logits = head(e[:, 0], e[:, 1])
        loss = F.cross_entropy(logits, torch.from_numpy(bins), reduction="none")
        loss = (loss * w).sum() / w.sum()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(loss.item())
    return encoder.eval(), losses


@torch.no_grad()
def embed(encoder: PixelEncoder, frames: np.ndarray, batch: int = 2048) -> np.ndarray:
    """frames: (F, 42, 42) (or (F, 84, 84, 3), an rgb encoder) uint8 -> (F, D) float32 unit
    embeddings."""
    out = []
    for lo in range(0, len(frames), batch):
        obs = torch.from_numpy(np.array(frames[lo : lo + batch]))  # a copy: memmaps are read-only
        out.append(F.normalize(encoder(obs), dim=-1).numpy())
    return np.concatenate(out) if out else np.zeros((0, 1), np.float32)


def reads_rgb(heads: PairHeads | None) -> bool:
    """Whether the heads' encoder reads the camera's RGB frames (``reach.encoder=rgb``), not
    the 42×42 grey model views."""
    return heads is not None and heads.encoder is not None and heads.encoder.rgb


def stage_frames(cat: Catalog, cache_dir: Path, encoder: str) -> np.ndarray:
    """All of ``cat``'s frames as the stage's encoder reads them: (F, 42, 42) grey model views,
    or (F, 84, 84, 3) RGB for ``reach.encoder=rgb`` (a one-line ConfigError at another size:
    the rgb encoder's layers are sized for the default camera)."""
    if encoder != "rgb":
        return MemoryFrames(cat, cache_dir).array
    frames = rgb_frames(cat, cache_dir)
    if frames.shape[1:] != RGB_SHAPE:
        raise ConfigError(
            f"reach.encoder=rgb reads {RGB_SHAPE[0]}x{RGB_SHAPE[1]} RGB frames; this dataset's "
            f"are {frames.shape[2]}x{frames.shape[1]}"
        )
    return frames


def view_features(system: torch.nn.Module, heads: PairHeads, frames: np.ndarray) -> np.ndarray:
    """frames: (F, 42, 42) uint8 (or (F, 84, 84, 3) for an rgb encoder) -> (F, D) the unit
    features ``heads`` read."""
    if heads.encoder is not None:
        return embed(heads.encoder, frames)
    return unit_features(system, frames)


def fit_reach(
    system: torch.nn.Module,
    frames: np.ndarray,
    cat: Catalog,
    cfg: ReachConfig,
    seed: int,
    val_fraction: float,
) -> tuple[PairHeads, dict[str, Any]]:
    """frames: (F, 42, 42) uint8, all of ``cat``'s. Encode every frame (training the pixel
    encoder first for ``encoder=pixels``), train both heads on the fit's training segments
    (the same seeded split) and calibrate them on its validation segments -> (heads, the
    summary's ``reach`` dict)."""
    check_reach_config(cfg)
    start = time.perf_counter()
    spans = segment_spans(cat)
    train, val = split_segments(len(spans), val_fraction, seed)
    encoder, losses = None, []
    odo = catalog_odometry(cat) if cfg.labels == "odometry" or cfg.beside > 0 else None
    if cfg.encoder in PIXEL_ENCODERS:
        dim = int(system.cfg.dim)
        encoder, losses = train_encoder(frames, spans[train], cfg, seed, dim, odo)
        u = torch.from_numpy(embed(encoder, frames))  # (F, D)
    else:
        u = torch.from_numpy(unit_features(system, frames))
    heads = train_heads(u, cat, spans[train], cfg, seed, odo)
    heads.encoder = encoder
    report = calibration(heads, u, cat, spans[val], cfg, seed) if len(val) else {}
    report["encoder"], report["labels"] = cfg.encoder, cfg.labels
    if losses:  # the encoder's loss, mean of its first and last tenth of steps
        tenth = max(1, len(losses) // 10)
        report["encoder_loss"] = [
            round(float(np.mean(losses[:tenth])), 4),
            round(float(np.mean(losses[-tenth:])), 4),
        ]
    report["seconds"] = round(time.perf_counter() - start, 1)
    return heads, report


def save_heads(ckpt_path: Path, heads: PairHeads, cfg: ReachConfig, report: dict) -> None:
    """Write the heads into the checkpoint file (atomically) under the key ``reach``."""
    ckpt = torch.load(ckpt_path, map_location="cpu", weights_only=False)
    ckpt["reach"] = {"cfg": to_dict(cfg), "state_dict": heads.state_dict(), "report": report}
    tmp = ckpt_path.with_suffix(".tmp")
    torch.save(ckpt, tmp)
    tmp.replace(ckpt_path)


def load_heads(ckpt: dict[str, Any], dim: int) -> tuple[PairHeads, ReachConfig] | None:
    """The heads a checkpoint dict carries, or None (a checkpoint from before the stage)."""
    blob = ckpt.get("reach")
    if not blob:
        return None
    # heads saved before reach.encoder existed read φ (the key's default is pixels now)
    cfg = from_dict(ReachConfig, {"encoder": "features", **blob["cfg"]})
    heads = PairHeads(dim, cfg.hidden, encoder=cfg.encoder)
    heads.load_state_dict(blob["state_dict"])
    return heads.eval(), cfg
