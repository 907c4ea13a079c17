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

Then both heads are trained on the chosen features, frozen, and calibrated on the held-out
segments. The encoder and the heads each train under a Lightning Trainer (learn/reach_fit.py,
learn/reach_trainer.py); a resume of either part's checkpoint continues the stage there.
"""

from __future__ import annotations

import time
from functools import partial
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
import torch.nn.functional as F

from vaimitate.config import ConfigError, FitConfig, ReachConfig, from_dict, to_dict
from vaimitate.data.datamodule import segment_spans, split_segments
from vaimitate.data.frames import Catalog, MemoryFrames, rgb_frames
from vaimitate.learn.reach import Frames, calibration, check_reach_config, unit_features
from vaimitate.learn.reach_batches import (
    ENCODER_TAG,
    HEADS_TAG,
    PairData,
    draw_feature_pairs,
    draw_frame_pairs,
)
from vaimitate.learn.reach_fit import EncoderFit, HeadsFit
from vaimitate.learn.reach_trainer import ReachTrainers, reach_part
from vaimitate.models.reach import PIXEL_ENCODERS, PairHeads, PixelEncoder, start_from_trunk

RGB_SHAPE = (84, 84, 3)
"""the frames ``reach.encoder=rgb`` reads: the default camera's (config.CameraConfig)"""
RETIRED = ("labels", "near_m", "near_deg", "beside")
"""reach settings of old checkpoints that no longer exist (their variants lost): dropped when a
checkpoint is read, refused anywhere else"""


class Reached(NamedTuple):
    """What the stage gives back."""

    heads: PairHeads
    """the trained heads (with their pixel encoder, if any), in eval mode on the CPU"""
    report: dict[str, Any]
    """the summary's ``reach`` dict"""
    global_zero: bool
    """whether this process is rank zero (the one that saves)"""


def current_reach(reach: dict[str, Any]) -> dict[str, Any]:
    """A stored reach config's dict without the ``RETIRED`` settings."""
    return {k: v for k, v in reach.items() if k not in RETIRED}


def current_fit(cfg: dict[str, Any]) -> dict[str, Any]:
    """A stored FitConfig dict without the ``RETIRED`` reach settings (an old checkpoint's)."""
    if not isinstance(cfg.get("reach"), dict):
        return cfg
    return {**cfg, "reach": current_reach(cfg["reach"])}


def train_encoder(
    frames: np.ndarray,
    spans: np.ndarray,
    cfg: FitConfig,
    dim: int,
    trainers: ReachTrainers,
    resume: Path | None = None,
    data_fingerprint: str = "",
    trunk: torch.nn.Module | None = None,
) -> EncoderFit:
    """frames: (F, 42, 42) uint8 (or, ``reach.encoder=rgb``, (F, 84, 84, 3)); spans: the
    training segments; trunk: the state network whose first convs start the encoder
    (``reach.encoder=trunk``) -> the trained part (``.encoder``, ``.loss_report()``), on the CPU."""
    module = EncoderFit(cfg, dim, data_fingerprint)
    if trunk is not None:
        try:
            start_from_trunk(module.encoder, trunk)
        except ValueError as e:
            raise ConfigError(f"reach.encoder=trunk: {e}") from None
    steps = cfg.reach.encoder_steps
    if steps:
        draw = partial(draw_frame_pairs, frames, Frames(spans, len(frames)), cfg.reach)
        data = PairData(draw, steps, cfg.seed, ENCODER_TAG)
        trainers.fit(module, data, "encoder", steps, resume)
    return module.cpu().eval()


def train_heads(
    u: torch.Tensor,
    action: np.ndarray,
    spans: np.ndarray,
    cfg: FitConfig,
    trainers: ReachTrainers,
    encoder: PixelEncoder | None = None,
    resume: Path | None = None,
    data_fingerprint: str = "",
    encoder_loss: list[float] | None = None,
) -> tuple[HeadsFit, bool]:
    """u: (F, D) unit features of every frame; action: (F,) recorded actions; spans: the
    training segments; encoder: the pixel encoder u came from -> (the trained part, on the CPU,
    with ``.heads``; whether this process is rank zero)."""
    module = HeadsFit(cfg, u.shape[1], data_fingerprint, encoder_loss)
    if encoder is not None:
        module.heads.encoder.load_state_dict(encoder.state_dict())
    draw = partial(draw_feature_pairs, u.numpy(), action, Frames(spans, len(u)), cfg.reach)
    data = PairData(draw, cfg.reach.steps, cfg.seed, HEADS_TAG)
    trainer = trainers.fit(module, data, "heads", cfg.reach.steps, resume)
    return module.cpu().eval(), trainer.is_global_zero


def encoder_of(heads_ckpt: Path, cfg: FitConfig, dim: int) -> PixelEncoder:
    """The pixel encoder a heads part's checkpoint carries."""
    state = torch.load(heads_ckpt, map_location="cpu", weights_only=False)["state_dict"]
    prefix = "heads.encoder."
    encoder = PixelEncoder(dim, rgb=cfg.reach.encoder == "rgb")
    encoder.load_state_dict({k[len(prefix) :]: v for k, v in state.items() if k.startswith(prefix)})
    return encoder.eval()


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
    cfg: FitConfig,
    trainers: ReachTrainers,
    resume: Path | None = None,
) -> Reached:
    """frames: (F, 42, 42) uint8, all of ``cat``'s (or (F, 84, 84, 3), reach.encoder=rgb).
    Encode every frame (training the pixel encoder first for ``encoder=pixels``), train both
    heads on the fit's training segments (the same seeded split) and calibrate them on its
    validation segments. resume: a part's checkpoint (learn/reach_trainer.py) to go on from."""
    rc, start = cfg.reach, time.perf_counter()
    check_reach_config(rc)
    spans = segment_spans(cat)
    train, val = split_segments(len(spans), cfg.val_fraction, cfg.seed)
    part, dim, fp = reach_part(resume), int(system.cfg.dim), cat.fingerprint
    encoder, loss = None, None
    if rc.encoder in PIXEL_ENCODERS and part == "heads":
        encoder = encoder_of(resume, cfg, dim)
        loss = torch.load(resume, map_location="cpu", weights_only=False)["hyper_parameters"][
            "encoder_loss"
        ]
    elif rc.encoder in PIXEL_ENCODERS:
        at = resume if part == "encoder" else None
        trunk = system.state_model if rc.encoder == "trunk" else None
        fitted = train_encoder(frames, spans[train], cfg, dim, trainers, at, fp, trunk)
        encoder, loss = fitted.trained_encoder(), fitted.loss_report() if rc.encoder_steps else None
    u = torch.from_numpy(
        embed(encoder, frames) if encoder is not None else unit_features(system, frames)
    )
    at = resume if part == "heads" else None
    fitted, zero = train_heads(u, cat.action, spans[train], cfg, trainers, encoder, at, fp, loss)
    heads = fitted.heads
    report = calibration(heads, u, cat, spans[val], rc, cfg.seed) if len(val) and zero else {}
    report["encoder"] = rc.encoder
    if loss:  # the encoder's loss, mean of its first and last tenth of steps
        report["encoder_loss"] = loss
    report["seconds"] = round(time.perf_counter() - start, 1)
    return Reached(heads, report, zero)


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
    cfg = from_dict(ReachConfig, {"encoder": "features", **current_reach(blob["cfg"])})
    heads = PairHeads(dim, cfg.hidden, encoder=cfg.encoder)
    heads.load_state_dict(blob["state_dict"])
    return heads.eval(), cfg
