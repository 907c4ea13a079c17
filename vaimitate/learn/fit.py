"""`vaimitate fit`: one training run in its own folder, resumable, with everything evaluation needs.

A run folder holds:
    config.yaml          the resolved FitConfig, the dataset path and fingerprint
    checkpoints/         last.ckpt and best.ckpt (lowest val/loss); each alone rebuilds the model
    logs/version_K/      metrics.csv of every logged metric (CSVLogger), one version a (re)start
    summary.json         epochs, wall time, final validation metrics, the stop threshold,
                         goal use (switch-step accuracy, accuracy by horizon), and ``reach``:
                         the reach stage's calibration on held-out segments

The reach stage (learn/reach_stage.py) runs after the main fit: heads (and, by default, their
pixel encoder) for the `nav` agent, saved in last.ckpt under the key ``reach``. Its parts train
under Trainers of their own with the same accelerator, devices and precision, and write
checkpoints/reach/<part>.ckpt as they go: ``--resume`` of one continues the stage from there.
"""

from __future__ import annotations

import dataclasses
import json
import re
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, nullcontext
from datetime import datetime
from pathlib import Path

import lightning as L
import torch
import yaml
from lightning.pytorch.callbacks import ModelCheckpoint, ProgressBar
from lightning.pytorch.loggers import CSVLogger

from vaimitate.config import FitConfig, to_dict
from vaimitate.data.datamodule import WindowDataModule, fewest_windows
from vaimitate.learn.checkpoint import FitError, cfg_from_checkpoint, check_resume
from vaimitate.learn.progress import progress_callbacks, quiet
from vaimitate.learn.reach import check_reach_config
from vaimitate.learn.reach_run import reach_stage, resume_reach
from vaimitate.learn.reach_trainer import ReachTrainers, reach_part
from vaimitate.learn.system import FORWARD_LOSSES, MODELS, VARSystem
from vaimitate.models import FUSIONS

STAGES = ("all", "main", "reach")
"""`fit --stage`: both stages, the main fit only, or the reach stage on a checkpoint"""

PRECISIONS = ("32-true", "bf16-mixed")


def check_variants(cfg: FitConfig) -> None:
    for what, key, valid in (
        ("model", cfg.model, MODELS),
        ("fusion", cfg.fusion, FUSIONS),
        ("loss", cfg.loss, FORWARD_LOSSES),
        ("precision", cfg.precision, PRECISIONS),
    ):
        if key not in valid:
            raise FitError(f"unknown {what} '{key}' (valid: {', '.join(sorted(valid))})")


def run_name(cfg: FitConfig) -> str:
    variant = cfg.model if cfg.model == "inverse" else f"{cfg.model}-{cfg.fusion}-{cfg.loss}"
    return f"{datetime.now():%Y%m%d-%H%M%S}-{variant}-s{cfg.seed}"


def fit(
    data: Path,
    cfg: FitConfig,
    runs: Path = Path("runs"),
    devices: int | str = "auto",
    resume: Path | None = None,
    name: str | None = None,
    accelerator: str = "auto",
    fast_dev_run: bool | int = False,
    progress: bool = True,
    callbacks: Sequence[L.Callback] = (),
    stage: str = "all",
) -> Path:
    """Train one model on the dataset in ``data``; returns the run folder.

    stage: all (the main fit, then the reach stage if ``cfg.reach.enabled``), main (the main fit
    only) or reach (only the reach stage, into the ``resume`` checkpoint: heads for a
    checkpoint fit before the stage existed, or new ``reach.*`` settings). A ``resume`` of a
    reach part's checkpoint (checkpoints/reach/) continues that stage, all or reach alike.

    progress: a live bar where stdout is a terminal, else one line per epoch (learn/progress.py).
    callbacks: more Lightning callbacks for the Trainer (bench/bench_fit.py's clock).
    """
    if stage not in STAGES:
        raise FitError(f"unknown stage '{stage}' (valid: {', '.join(STAGES)})")
    check_reach_config(cfg.reach)

    def reach_trainers(run: Path) -> ReachTrainers:  # this call's devices, precision, progress
        return ReachTrainers(
            run, accelerator, devices, cfg.precision, cfg.log_every, progress, tuple(callbacks)
        )

    if reach_part(resume) is not None:
        if stage == "main":
            raise FitError(f"{resume} is a reach stage checkpoint: resume it with --stage all")
        run = Path(resume).resolve().parents[2]  # runs/<name>/checkpoints/reach/<part>.ckpt
        resume_reach(Path(resume), Path(data), cfg.reach, reach_trainers(run))
        return run
    if stage == "reach":
        if resume is None:
            raise FitError("--stage reach needs --resume CKPT: the checkpoint to add heads to")
        # the checkpoint's own fit (its split and seed) with this call's reach settings, and
        # this call's way to run them (precision, compile)
        how = {"reach": cfg.reach, "precision": cfg.precision, "compile": cfg.compile}
        done = dataclasses.replace(cfg_from_checkpoint(resume), **how)
        if cfg.compile:
            _check_compiler(accelerator)
        run = Path(resume).resolve().parent.parent
        with _compile_errors() if cfg.compile else nullcontext():
            reach_stage(Path(resume), Path(data), done, reach_trainers(run))
        return run
    check_variants(cfg)
    if cfg.compile:
        _check_compiler(accelerator)
    dm = WindowDataModule(data, cfg)
    cfg = dataclasses.replace(cfg, log_every=min(cfg.log_every, _fewest_batches(dm, cfg)))
    if resume is not None:
        check_resume(resume, cfg, dm.cat.fingerprint)
        run = Path(resume).resolve().parent.parent  # runs/<name>/checkpoints/last.ckpt
    else:
        run = Path(runs) / (name or run_name(cfg))
    run.mkdir(parents=True, exist_ok=True)
    resolved = {
        "fit": to_dict(cfg),
        "data": str(Path(data).resolve()),
        "data_fingerprint": dm.cat.fingerprint,
        "devices": devices,
    }
    (run / "config.yaml").write_text(yaml.safe_dump(resolved, sort_keys=False))

    L.seed_everything(cfg.seed, workers=True, verbose=False)
    model = VARSystem(cfg, env=dm.cat.env, data_fingerprint=dm.cat.fingerprint)
    if cfg.compile:
        # compute_losses, not Module.compile: the networks run through methods (trunk, features)
        # rather than forward. An instance attribute: the state_dict and checkpoints are unchanged
        model.compute_losses = torch.compile(model.compute_losses)  # type: ignore[method-assign]
    has_val = cfg.val_fraction > 0
    ckpt = ModelCheckpoint(
        dirpath=run / "checkpoints",
        filename="best",
        monitor="val/loss" if has_val else None,
        mode="min",
        enable_version_counter=False,
    )
    # A checkpoint of its own for the last epoch: since Lightning 2.6, save_last=True writes
    # last.ckpt only when a best checkpoint is written, so it was a copy of best.ckpt.
    last = ModelCheckpoint(
        dirpath=run / "checkpoints",
        filename="last",
        monitor=None,
        save_top_k=1,
        enable_version_counter=False,
    )
    # a bar redraws with the logger's rhythm, not every step
    shown = progress_callbacks(cfg.log_every) if progress else []
    all_callbacks = [ckpt, last, *shown, *callbacks]
    multi = devices not in ("auto", 1, "1") and int(devices) > 1
    # a resume writes into its own run's checkpoints/: that it is not empty is no news
    full = f"Checkpoint directory {re.escape(str(run / 'checkpoints'))} exists and is not empty\\.$"
    expected = [full] if resume is not None else []
    with quiet(expected):
        trainer = L.Trainer(
            accelerator=accelerator,
            devices=devices,
            strategy="ddp" if multi else "auto",
            max_epochs=cfg.max_epochs,
            precision=cfg.precision,
            gradient_clip_val=cfg.grad_clip,
            log_every_n_steps=cfg.log_every,
            # None, not 1.0: an explicit 1.0 makes Lightning say it will use 100% of the batches
            limit_train_batches=None if cfg.limit_train_batches == 1.0 else cfg.limit_train_batches,
            reload_dataloaders_every_n_epochs=1,
            callbacks=all_callbacks,
            # one CSV per (re)start: logs/version_0/metrics.csv, version_1 after a resume. A single
            # file would be truncated by CSVLogger when a resumed run reopens its folder.
            logger=CSVLogger(run, name="logs"),
            default_root_dir=run,
            enable_progress_bar=any(isinstance(c, ProgressBar) for c in all_callbacks),
            enable_model_summary=False,
            fast_dev_run=fast_dev_run,
            # CPU kernels are deterministic as they are; on a GPU ask for deterministic kernels
            # (index_put/scatter backward use atomics), warning where none exists
            num_sanity_val_steps=0,
            deterministic="warn" if torch.cuda.is_available() else False,
            limit_val_batches=None if has_val else 0,
        )
        start = time.perf_counter()
        _fit_model(trainer, model, dm, resume, cfg)
    if trainer.is_global_zero:
        _summary(run, trainer, model, time.perf_counter() - start, ckpt)
    if stage == "all" and cfg.reach.enabled and not fast_dev_run:
        trainer.strategy.barrier("summary")  # every rank trains the reach stage's parts
        last = run / "checkpoints" / "last.ckpt"
        with _compile_errors() if cfg.compile else nullcontext():
            reach_stage(last, Path(data), cfg, reach_trainers(run))
    return run


def _fewest_batches(dm: WindowDataModule, cfg: FitConfig) -> int:
    """The fewest training batches an epoch can have (at least 1).

    fit logs every min(log_every, this) steps: Lightning warns of an epoch shorter than the
    logging interval (small data), and the system's metric updates follow cfg.log_every.
    """
    fewest = fewest_windows(dm.train_spans, cfg.window) // cfg.batch_size
    limit = cfg.limit_train_batches
    fewest = min(fewest, int(limit)) if limit > 1 else int(fewest * limit)
    return max(1, fewest)


@contextmanager
def _compile_errors() -> Iterator[None]:
    """torch.compile's own errors (dynamo, inductor) raised inside as one line (FitError)."""
    try:
        yield
    except Exception as e:
        if not type(e).__module__.startswith(("torch._dynamo", "torch._inductor")):
            raise
        first = (str(e).strip().splitlines() or [""])[0][:200]
        msg = f"compile=true failed ({type(e).__name__}: {first}); fit without it"
        raise FitError(msg) from None


def _check_compiler(accelerator: str) -> None:
    """compile=true: compile a one-line function on the device the Trainer will use first, so a
    missing C++ compiler (inductor's CPU backend) fails in seconds, before the data, the run
    folder and the Trainer, rather than at the first training step."""
    gpu = accelerator in ("auto", "gpu", "cuda") and torch.cuda.is_available()
    with _compile_errors():
        torch.compile(lambda x: x * 2 + 1)(torch.ones(2, device="cuda" if gpu else "cpu"))


def _fit_model(
    trainer: L.Trainer, model: VARSystem, dm: WindowDataModule, resume: Path | None, cfg: FitConfig
) -> None:
    """trainer.fit, with a torch.compile failure as one line (FitError)."""
    # torch.compile compiles at the first step: an op it cannot compile fails here
    with _compile_errors() if cfg.compile else nullcontext():
        trainer.fit(model, datamodule=dm, ckpt_path=str(resume) if resume else None)


def _summary(
    run: Path, trainer: L.Trainer, model: VARSystem, seconds: float, ckpt: ModelCheckpoint
) -> None:
    metrics = {k: round(float(v), 6) for k, v in trainer.callback_metrics.items()}
    summary = {
        "epochs": trainer.current_epoch,
        "global_steps": trainer.global_step,
        "wall_seconds": round(seconds, 1),
        "stop_threshold": float(model.stop_threshold),
        "best_checkpoint": ckpt.best_model_path or None,
        "last_checkpoint": str(run / "checkpoints" / "last.ckpt"),
        "metrics": metrics,
        # switch-step accuracy/NLL and accuracy by steps-to-goal (1..T) of the last validation
        "goal_use": model.goal_use_figures or None,
    }
    (run / "summary.json").write_text(json.dumps(summary, indent=1))
