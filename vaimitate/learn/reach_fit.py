"""The reach stage's two LightningModules, around the plain modules of models/reach.py.

- ``EncoderFit`` (reach.encoder=pixels or rgb): a ``PixelEncoder`` trained end to end from
  the frames on the gap bins, through a ``ReachHead`` that is then dropped;
- ``HeadsFit``: the ``PairHeads`` (reachability head and local controller) on the frozen unit
  features of every frame, the pixel encoder (if any) carried along, frozen, so that its
  checkpoint alone rebuilds the heads the nav agent loads.

Both store the whole ``FitConfig`` and their part in their hyper-parameters: a part's checkpoint
(learn/reach_trainer.py) says how to resume it. Weights depend on ``cfg.seed`` only.
"""

from __future__ import annotations

from typing import Any

import lightning as L
import torch
import torch.nn.functional as F
from torch import Tensor

from vaimitate.config import FitConfig, from_dict, to_dict
from vaimitate.learn.reach_batches import FeaturePairs, FramePairs
from vaimitate.learn.reach_losses import controller_loss, gap_bin_loss
from vaimitate.models.reach import PairHeads, PixelEncoder, ReachHead

PARTS = ("encoder", "heads")
"""the reach stage's parts, in the order they train"""


def _fit_config(cfg: FitConfig | dict[str, Any]) -> FitConfig:
    return cfg if isinstance(cfg, FitConfig) else from_dict(FitConfig, cfg)


class EncoderFit(L.LightningModule):
    """The pixel encoder's training: unit embeddings of both views of a pair, gap-bin logits.

    Its conv weights are channels_last while it trains (about 1.4x faster a step on a 2-core
    CPU, docs/reach-profile.md; the same function) and ``cfg.compile`` compiles the pair loss,
    as it compiles the main fit's."""

    def __init__(self, cfg: FitConfig | dict[str, Any], dim: int, data_fingerprint: str = ""):
        """cfg: the fit's config (or its ``to_dict``); dim: D, the embeddings' size."""
        super().__init__()
        cfg = _fit_config(cfg)
        hparams = {"cfg": to_dict(cfg), "dim": dim, "part": "encoder"}
        self.save_hyperparameters({**hparams, "data_fingerprint": data_fingerprint})
        self.cfg = cfg.reach
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(cfg.seed)
            self.encoder = PixelEncoder(dim, rgb=cfg.reach.encoder == "rgb")
            self.head = ReachHead(dim, cfg.reach.hidden)
        self.encoder.to(memory_format=torch.channels_last)
        if cfg.compile:  # an instance attribute: the state_dict and checkpoints are unchanged
            self.pair_loss = torch.compile(self.pair_loss)  # type: ignore[method-assign]
        # the loss summed over the first and the last tenth of the steps (the report's figures)
        self.register_buffer("loss_sums", torch.zeros(2))
        self.tenth = max(1, cfg.reach.encoder_steps // 10)

    def pair_loss(self, frames: Tensor, bins: Tensor, weight: Tensor) -> Tensor:
        """frames: (2B, 42, 42) (or (2B, 84, 84, 3)) uint8, views 2b and 2b+1 a pair; bins: (B,)
        int64; weight: (B,) -> () the weighted gap-bin loss of their unit embeddings."""
        e = F.normalize(self.encoder(frames), dim=-1).view(len(bins), 2, -1)  # (B, 2, D)
        return gap_bin_loss(self.head(e[:, 0], e[:, 1]), bins, weight)

    def training_step(self, batch: FramePairs, batch_idx: int) -> Tensor:
        loss = self.pair_loss(batch.frames, batch.bins, batch.weight)
        step = self.global_step  # the optimiser steps before this one
        if step < self.tenth:
            self.loss_sums[0] += loss.detach()
        if step >= self.cfg.encoder_steps - self.tenth:
            self.loss_sums[1] += loss.detach()
        self.log("train/loss", loss, prog_bar=True)
        return loss

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.parameters(), lr=self.cfg.encoder_lr)

    def trained_encoder(self) -> PixelEncoder:
        """The encoder, on the CPU, in eval mode and the default memory format again."""
        return self.encoder.cpu().eval().to(memory_format=torch.contiguous_format)

    def loss_report(self) -> list[float]:
        """[mean loss of the first tenth of the steps, of the last tenth]."""
        return [round(float(s) / self.tenth, 4) for s in self.loss_sums.cpu()]


class HeadsFit(L.LightningModule):
    """Both heads on pairs of precomputed unit features; the pixel encoder rides along, frozen."""

    def __init__(
        self,
        cfg: FitConfig | dict[str, Any],
        dim: int,
        data_fingerprint: str = "",
        encoder_loss: list[float] | None = None,
    ):
        """encoder_loss: the encoder part's ``loss_report``, kept for the stage's report."""
        super().__init__()
        cfg = _fit_config(cfg)
        self.save_hyperparameters(
            {
                "cfg": to_dict(cfg),
                "dim": dim,
                "part": "heads",
                "data_fingerprint": data_fingerprint,
                "encoder_loss": encoder_loss,
            }
        )
        self.cfg = cfg.reach
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(cfg.seed)
            # the heads first: their weights do not depend on whether an encoder follows
            self.heads = PairHeads(dim, cfg.reach.hidden, encoder=cfg.reach.encoder)
        if self.heads.encoder is not None:
            self.heads.encoder.requires_grad_(False)

    def training_step(self, batch: FeaturePairs, batch_idx: int) -> Tensor:
        terms = {
            "reach": gap_bin_loss(self.heads.reach(batch.u_i, batch.u_j), batch.bins, batch.weight),
            "controller": controller_loss(
                self.heads.controller(batch.c_i, batch.c_j), batch.action
            ),
        }
        loss = terms["reach"] + terms["controller"]
        self.log_dict({f"train/{k}": v for k, v in terms.items()})
        self.log("train/loss", loss, prog_bar=True)
        return loss

    def configure_optimizers(self) -> torch.optim.Optimizer:
        trained = [*self.heads.reach.parameters(), *self.heads.controller.parameters()]
        return torch.optim.Adam(trained, lr=self.cfg.lr)


MODULES: dict[str, type[L.LightningModule]] = {"encoder": EncoderFit, "heads": HeadsFit}
"""a part's LightningModule, by the part a checkpoint names"""
