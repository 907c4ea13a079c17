"""`fit`'s reach stage in a run folder: from a checkpoint to its heads and its summary.

``reach_stage`` trains the heads on a main checkpoint (learn/reach_stage.py ``fit_reach``),
saves them into it under ``reach`` and puts their calibration in the run's summary.json.
``resume_reach`` continues an interrupted stage from one of its parts' checkpoints
(``checkpoints/reach/encoder.ckpt`` or ``heads.ckpt``, learn/reach_trainer.py), with the
settings that part was started with; the main checkpoint is the run's ``last.ckpt``.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import torch

from vaimitate.config import FitConfig, ReachConfig, from_dict
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import FitError, load_system
from vaimitate.learn.reach_stage import current_fit, fit_reach, save_heads, stage_frames
from vaimitate.learn.reach_trainer import ReachTrainers


def reach_stage(
    checkpoint: Path,
    data: Path,
    cfg: FitConfig,
    trainers: ReachTrainers,
    resume: Path | None = None,
) -> dict[str, Any]:
    """Train the reach heads on ``checkpoint``'s features, save them into it, and put their
    calibration in the run's summary.json under ``reach`` (rank zero) -> the report."""
    system = load_system(checkpoint)
    cat = load_catalog(data)
    if system.data_fingerprint and system.data_fingerprint != cat.fingerprint:
        raise FitError(f"checkpoint {checkpoint} was trained on another dataset than {data}")
    frames = stage_frames(cat, Path(data) / ".cache", cfg.reach.encoder)
    heads, report, zero = fit_reach(system, frames, cat, cfg, trainers, resume)
    if not zero:
        return report
    save_heads(checkpoint, heads, cfg.reach, report)
    summary_path = Path(checkpoint).resolve().parent.parent / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    summary["reach"] = report
    summary_path.write_text(json.dumps(summary, indent=1))
    print(
        f"reach stage: {report.get('seconds')} s, AUC(same place vs success region) "
        f"{report.get('auc_near_vs_region')}, controller accuracy by gap "
        f"{report.get('controller_acc_by_gap')}",
        flush=True,
    )
    return report


def resume_reach(
    part_ckpt: Path, data: Path, reach: ReachConfig, trainers: ReachTrainers
) -> dict[str, Any]:
    """Continue the reach stage from a part's checkpoint; ``reach``: this call's settings,
    which must be the part's own (a FitError names the ones that differ)."""
    meta = torch.load(part_ckpt, map_location="cpu", weights_only=False)["hyper_parameters"]
    stored = from_dict(FitConfig, current_fit(meta["cfg"]))
    diff = [
        f"reach.{f.name}={getattr(stored.reach, f.name)!r} (now {getattr(reach, f.name)!r})"
        for f in dataclasses.fields(ReachConfig)
        if getattr(stored.reach, f.name) != getattr(reach, f.name)
    ]
    if diff:
        raise FitError(f"checkpoint {part_ckpt} resumes the reach stage with " + ", ".join(diff))
    main = Path(part_ckpt).resolve().parents[1] / "last.ckpt"  # checkpoints/reach/<part>.ckpt
    if not main.is_file():
        raise FitError(f"reach checkpoint {part_ckpt} has no main checkpoint {main} beside it")
    return reach_stage(main, data, stored, trainers, resume=part_ckpt)
