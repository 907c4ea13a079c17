"""The reach stage's Trainers: one per part, with the main fit's conveniences.

Each part (learn/reach_fit.py ``PARTS``) trains for a fixed number of steps in one epoch under
a Lightning ``Trainer`` set like the main fit's: ``accelerator`` and ``devices`` as `fit` got
them (DDP for several), the fit's ``precision``, a bar on a terminal and a ``StepLine`` every
few steps elsewhere (learn/progress.py), a CSV log under ``logs/reach-<part>/``. Its checkpoint,
``checkpoints/reach/<part>.ckpt`` of the run folder, is written every tenth of the part's steps
and at its end; `fit --resume` of it continues the stage from there (learn/reach_run.py).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import lightning as L
import torch
from lightning.pytorch.callbacks import ProgressBar
from lightning.pytorch.loggers import CSVLogger

from vaimitate.learn.progress import progress_callbacks, quiet
from vaimitate.learn.reach_fit import PARTS

CHECKPOINTS = 10
"""checkpoints a part writes over its steps (the last at its end)"""
LINES = 20
"""progress lines a part prints off a terminal"""


def part_checkpoint(run: Path, part: str) -> Path:
    """Where a run's reach part keeps its checkpoint."""
    return Path(run) / "checkpoints" / "reach" / f"{part}.ckpt"


def reach_part(path: Path | None) -> str | None:
    """The part a reach checkpoint is of ("encoder", "heads"), None for any other file (the
    main fit's checks say what is wrong with one that is no checkpoint)."""
    if path is None or not Path(path).is_file():
        return None
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=False)
    except Exception:  # noqa: BLE001 - not ours to judge: the main fit's reader names it
        return None
    meta = ckpt.get("hyper_parameters") if isinstance(ckpt, dict) else None
    part = meta.get("part") if isinstance(meta, dict) else None
    return part if part in PARTS else None


class PartCheckpoint(L.Callback):
    """Writes the part's checkpoint every ``every`` steps and at its last step, atomically (a
    write cut short leaves the previous checkpoint whole); if the part stops on an error or a
    Ctrl-C, says which checkpoint resumes it."""

    def __init__(self, path: Path, every: int) -> None:
        self.path, self.every, self.saved = Path(path), max(1, every), 0

    def on_train_batch_end(
        self, trainer: L.Trainer, pl_module: L.LightningModule, outputs: Any, batch: Any, i: int
    ) -> None:
        step = trainer.global_step
        if step % self.every and step != trainer.max_steps:
            return
        tmp = self.path.with_suffix(".tmp")
        trainer.save_checkpoint(tmp, weights_only=False)  # every rank calls it; rank zero writes
        if trainer.is_global_zero:
            tmp.replace(self.path)
        trainer.strategy.barrier("reach checkpoint")
        self.saved = step

    def on_exception(
        self, trainer: L.Trainer, pl_module: L.LightningModule, exception: BaseException
    ) -> None:
        if trainer.is_global_zero and self.saved:
            print(
                f"reach {self.path.stem} stopped at step {trainer.global_step}: "
                f"`vaimitate fit --resume {self.path}` goes on from step {self.saved}",
                file=sys.stderr,
                flush=True,
            )


@dataclass(frozen=True)
class ReachTrainers:
    """How the stage's Trainers run: the run folder and the main fit's device settings."""

    run: Path
    """the run folder (checkpoints/reach/, logs/reach-<part>/)"""
    accelerator: str = "auto"
    """Lightning accelerator, as `fit` got it"""
    devices: int | str = "auto"
    """Lightning devices, as `fit` got it (several: DDP)"""
    precision: str = "32-true"
    """the fit's precision"""
    log_every: int = 10
    """the fit's log_every: metrics and the bar's redraw"""
    progress: bool = True
    """a bar on a terminal, lines elsewhere; False: silent"""
    callbacks: Sequence[L.Callback] = field(default_factory=tuple)
    """more callbacks, for every part's Trainer"""

    def fit(
        self,
        module: L.LightningModule,
        data: L.LightningDataModule,
        part: str,
        steps: int,
        resume: Path | None = None,
    ) -> L.Trainer:
        """Train ``module`` for ``steps`` steps (from ``resume``'s, a checkpoint of this part)."""
        ckpt = part_checkpoint(self.run, part)
        ckpt.parent.mkdir(parents=True, exist_ok=True)
        every_line = math.ceil(steps / LINES)
        shown = progress_callbacks(self.log_every, steps=(f"reach {part}", every_line))
        callbacks = [PartCheckpoint(ckpt, math.ceil(steps / CHECKPOINTS)), *self.callbacks]
        callbacks += shown if self.progress else []
        multi = self.devices not in ("auto", 1, "1") and int(self.devices) > 1
        with quiet():
            trainer = L.Trainer(
                accelerator=self.accelerator,
                devices=self.devices,
                strategy="ddp" if multi else "auto",
                max_steps=steps,
                max_epochs=1,
                precision=self.precision,
                log_every_n_steps=min(self.log_every, steps),
                callbacks=callbacks,
                logger=CSVLogger(self.run / "logs", name=f"reach-{part}"),
                default_root_dir=self.run,
                enable_checkpointing=False,  # PartCheckpoint writes them
                enable_progress_bar=any(isinstance(c, ProgressBar) for c in callbacks),
                enable_model_summary=False,
                num_sanity_val_steps=0,
                limit_val_batches=0,
                deterministic="warn" if torch.cuda.is_available() else False,
            )
            trainer.fit(module, datamodule=data, ckpt_path=str(resume) if resume else None)
        return trainer
