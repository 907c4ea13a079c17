"""Reading a fit's checkpoint: its stored settings, whether a resume may use it, the system.

``load_system`` rebuilds a trained ``VARSystem`` from a checkpoint alone (config, env, dataset
fingerprint, stop threshold) with the reach stage's heads beside it; ``check_resume`` refuses a
checkpoint of another architecture or dataset with a ``FitError`` that names the difference.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from vaimitate.config import FitConfig, from_dict
from vaimitate.learn.reach_stage import current_fit, load_heads
from vaimitate.learn.system import VARSystem

ARCHITECTURE = ("model", "fusion", "loss", "dim", "window")
"""the keys that make two runs' weights interchangeable: a resume must not change them"""


class FitError(ValueError):
    """A fit that cannot start: the message names the problem."""


def _read(path: Path) -> dict[str, Any]:
    """The whole checkpoint (with its ``hyper_parameters``), or a FitError saying why it is
    unusable."""
    path = Path(path)
    if not path.is_file():
        raise FitError(f"checkpoint {path} does not exist")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=False)
        if "hyper_parameters" not in ckpt:  # a torch file, but not one of our checkpoints
            raise KeyError("hyper_parameters")
        return ckpt
    except Exception as e:  # noqa: BLE001 - any unreadable file is the same error to a user
        raise FitError(
            f"checkpoint {path} is not a vaimitate checkpoint ({type(e).__name__})"
        ) from None


def read_checkpoint_meta(path: Path) -> dict[str, Any]:
    """The hyper-parameters stored in a checkpoint, or a FitError saying why it is unusable (an
    old checkpoint's retired reach settings dropped: learn/reach_stage.py ``RETIRED``)."""
    meta = _read(path)["hyper_parameters"]
    return {**meta, "cfg": current_fit(meta["cfg"])} if isinstance(meta.get("cfg"), dict) else meta


def check_resume(path: Path, cfg: FitConfig, fingerprint: str) -> None:
    meta = read_checkpoint_meta(path)
    old = meta.get("cfg") or {}
    diff = [k for k in ARCHITECTURE if old.get(k) != getattr(cfg, k)]
    if diff:
        raise FitError(
            f"checkpoint {path} is from an incompatible run: "
            + ", ".join(f"{k}={old.get(k)!r} (now {getattr(cfg, k)!r})" for k in diff)
        )
    if meta.get("data_fingerprint") != fingerprint:
        raise FitError(
            f"checkpoint {path} was trained on a different dataset "
            f"(fingerprint {str(meta.get('data_fingerprint'))[:12]}, "
            f"now {fingerprint[:12]})"
        )


def load_system(path: Path) -> VARSystem:
    """A trained system from a checkpoint alone (config, env, fingerprint and threshold)."""
    ckpt = _read(path)  # read once here: checked, then its reach heads
    cfg = current_fit(ckpt["hyper_parameters"]["cfg"])
    system = VARSystem.load_from_checkpoint(path, map_location="cpu", cfg=cfg)
    system.eval()
    found = load_heads(ckpt, system.cfg.dim)
    # the reach stage's heads (None for a checkpoint without them); not part of the state_dict
    system.__dict__["reach_heads"] = found[0] if found else None
    return system


def cfg_from_checkpoint(path: Path) -> FitConfig:
    return from_dict(FitConfig, read_checkpoint_meta(path)["cfg"])
