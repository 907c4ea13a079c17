"""Typed configs with defaults in code; YAML files and ``--set key=value`` only override them.

Every config is a frozen dataclass. Unknown keys are errors that list the valid ones, so a typo in
a YAML file or on the command line never silently falls back to a default. The environment
and collection configs and the loader live here; `fit`'s configs in ``training.py`` and
`evaluate`'s in ``evaluation.py``, all importable from ``vaimitate.config``.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, TypeVar

import yaml

from vaimitate.config.evaluation import EvalConfig
from vaimitate.config.nav import NavConfig
from vaimitate.config.training import FitConfig, ReachConfig

ACTION_NAMES: tuple[str, ...] = ("forward", "turn_right", "turn_left", "noop")
"""The paper's action order and one-hot codes: index i is the one-hot e_i."""
FORWARD, RIGHT, LEFT, NOOP = 0, 1, 2, 3
"""the action ids, in ``ACTION_NAMES``' order (turn_right is clockwise)"""


class ConfigError(ValueError):
    """A config file or override that cannot be applied (unknown key, bad value)."""


@dataclass(frozen=True)
class CameraConfig:
    width: int = 84
    """rendered image width in pixels (stored as RGB)"""
    height: int = 84
    """rendered image height in pixels"""
    fov: float = 60.0
    """vertical field of view in degrees (pybullet's convention)"""
    height_m: float = 0.29
    """camera height above the floor (TurtleBot 2 RGB camera)"""
    forward_m: float = 0.10
    """camera offset ahead of the base centre along the base's x axis"""
    near: float = 0.05
    """near clipping plane in metres"""
    far: float = 12.0
    """far clipping plane in metres"""


@dataclass(frozen=True)
class EnvConfig:
    room: str = "default"
    """room layout: a name under configs/env/rooms/ or a path to a YAML layout"""
    camera: CameraConfig = field(default_factory=CameraConfig)
    """the first-person camera"""
    forward_step_m: float = 0.10
    """distance of one `forward` action (ZSI TurtleBot)"""
    turn_step_deg: float = 15.0
    """angle of one `turn_right` / `turn_left` action"""
    motion: str = "kinematic"
    """kinematic (set the pose exactly) or dynamic (wheel velocity control, 240 Hz physics)"""


@dataclass(frozen=True)
class CollectConfig:
    steps: int = 70_000
    """target total of stored transitions"""
    shard_size: int = 2_000
    """transitions per shard; fixes the shard seeds, so it is part of the dataset identity"""
    seed: int = 0
    """base seed; shard i uses a seed derived from (seed, i)"""
    noop_prob: float = 0.05
    """probability of choosing the no-op action"""
    repeat_min: int = 1
    """fewest repeats of a chosen action"""
    repeat_max: int = 5
    """most repeats of a chosen movement action"""
    noop_repeat_max: int = 2
    """most repeats of the no-op"""
    backup_m: float = 0.10
    """how far the robot backs up after a bump (not stored as a transition)"""
    bump_turn_min_deg: float = 90.0
    """smallest random turn after a bump"""
    bump_turn_max_deg: float = 270.0
    """largest random turn after a bump"""
    compression: str = "gzip"
    """HDF5 filter for rgb: gzip or lzf"""
    compression_level: int = 3
    """gzip level (1-9)"""
    chunk_frames: int = 20
    """frames per rgb chunk (about one training window)"""


__all__ = [
    "ACTION_NAMES",
    "FORWARD",
    "LEFT",
    "RIGHT",
    "NOOP",
    "CameraConfig",
    "CollectConfig",
    "ConfigError",
    "EnvConfig",
    "EvalConfig",
    "FitConfig",
    "NavConfig",
    "ReachConfig",
]

T = TypeVar("T")


def to_dict(cfg: Any) -> dict[str, Any]:
    """A config as plain nested dicts (what gets written next to runs and into shards)."""
    return dataclasses.asdict(cfg)


def to_json(cfg: Any) -> str:
    """Canonical JSON of a config: sorted keys, so equal configs give equal strings."""
    return json.dumps(to_dict(cfg), sort_keys=True)


def from_dict(cls: type[T], data: dict[str, Any], where: str = "") -> T:
    """Build ``cls`` from a (possibly partial, possibly nested) dict; unknown keys are errors."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where or cls.__name__}: expected a mapping, got {type(data).__name__}")
    by_name = {f.name: f for f in fields(cls)}  # type: ignore[arg-type]
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key not in by_name:
            valid = ", ".join(sorted(by_name))
            raise ConfigError(f"unknown config key '{where}{key}' (valid: {valid})")
        default = getattr(cls(), key)
        if dataclasses.is_dataclass(default):
            kwargs[key] = from_dict(type(default), value, where=f"{where}{key}.")
        else:
            kwargs[key] = _coerce(value, default, f"{where}{key}")
    return cls(**kwargs)


def _coerce(value: Any, default: Any, key: str) -> Any:
    """Match a value to the default's type (CLI overrides arrive as strings)."""
    if default is None or isinstance(value, type(default)) and not isinstance(value, bool):
        return value
    try:
        if isinstance(default, bool):
            if isinstance(value, str):
                if value.lower() in ("true", "1", "yes"):
                    return True
                if value.lower() in ("false", "0", "no"):
                    return False
                raise ValueError(value)
            return bool(value)
        if isinstance(default, (list, tuple)):
            items = yaml.safe_load(value) if isinstance(value, str) else value
            return type(default)(items)
        if isinstance(default, float) and isinstance(value, (int, float, str)):
            return float(value)
        if isinstance(default, int) and not isinstance(value, bool):
            as_float = float(value)
            if as_float != int(as_float):
                raise ValueError(value)
            return int(as_float)
        if isinstance(default, str):
            return str(value)
    except (TypeError, ValueError):
        pass
    raise ConfigError(f"bad value for '{key}': {value!r} (expected {type(default).__name__})")


def parse_overrides(pairs: list[str]) -> dict[str, Any]:
    """``["a.b=1", "c=x"]`` -> ``{"a": {"b": "1"}, "c": "x"}`` (values coerced later)."""
    out: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise ConfigError(f"override '{pair}' is not key=value")
        key, value = pair.split("=", 1)
        node = out
        *parents, leaf = key.strip().split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = yaml.safe_load(value) if value.strip() else value
    return out


def merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Deep merge of two plain dicts, ``over`` winning."""
    out = dict(base)
    for k, v in over.items():
        out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def read_yaml(path: Path) -> dict[str, Any]:
    """A YAML mapping, or a ConfigError naming the file."""
    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {path}") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"config file {path} is not valid YAML: {e}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path} must hold a mapping")
    return data


def load(cls: type[T], path: Path | None = None, overrides: list[str] | None = None) -> T:
    """Defaults in code, then the YAML file, then ``key=value`` overrides."""
    data: dict[str, Any] = read_yaml(path) if path else {}
    data = merge(data, parse_overrides(overrides or []))
    return from_dict(cls, data)
