"""Typed configs with defaults in code; YAML files and ``--set key=value`` only override them.

Every config is a frozen dataclass. Unknown keys are errors that list the valid ones, so a typo in
a YAML file or on the command line never silently falls back to a default.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, TypeVar

import yaml

ACTION_NAMES: tuple[str, ...] = ("forward", "turn_right", "turn_left", "noop")
"""The paper's action order and one-hot codes: index i is the one-hot e_i."""
NOOP = 3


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


@dataclass(frozen=True)
class ReachConfig:
    """`fit`'s last stage: heads on frozen features for the `nav` agent (learn/reach.py)."""

    enabled: bool = True
    """train the reachability head and the local controller after the main fit"""
    steps: int = 4000
    """optimiser steps (batches of pairs)"""
    batch_size: int = 512
    """pairs per batch"""
    lr: float = 1e-3
    """Adam learning rate"""
    hidden: int = 256
    """hidden width of both heads"""
    near: int = 2
    """pairs at most this many actions apart are "the same place" (bin 0)"""
    reach: int = 5
    """... at most this many are "reachable" (bins 0-1)"""
    max_gap: int = 10
    """positives are drawn at gaps 0..max_gap of one segment (bins 0-2)"""
    far_gap: int = 60
    """same-segment pairs at least this far apart are far (bin 3) ..."""
    far_weight: float = 0.2
    """... with this loss weight: a random walk in a small room comes back, so they are not
    sure negatives (other segments' frames are far with weight 1)"""
    controller_gap: int = 4
    """the local controller learns the first movement action toward frames 1..this ahead"""


@dataclass(frozen=True)
class FitConfig:
    model: str = "ours"
    """ours (view-action forward model), zsi (conventional forward model), inverse (Nair et al.)"""
    fusion: str = "concat"
    """how the action map joins the state map after conv2: concat or gated"""
    loss: str = "ntuple"
    """forward loss: regression (C-R), triplet (C-T) or ntuple (C-N)"""
    dim: int = 256
    """feature size D of phi(s)"""
    window: int = 20
    """transitions per training window; the goal is the window's last frame"""
    goal: str = "last"
    """goal relabelling: last (the window's last frame, as the paper); no other strategy yet"""
    batch_size: int = 16
    """windows per batch"""
    val_fraction: float = 0.1
    """share of segments held out for validation (split by segment, deterministic for a seed)"""
    max_epochs: int = 10
    """training epochs"""
    lr: float = 1e-3
    """Adam learning rate (the paper: 1e-4; with PyTorch's default init every model then stayed at
    the class prior for 10 epochs; not re-measured since the He init and centred input)"""
    grad_clip: float = 40.0
    """gradient-norm clip"""
    beta: float = 0.1
    """weight of the forward loss; the inverse loss gets 1 - beta (eq. 11)"""
    eta: float = 0.1
    """weight of the consistency loss (eq. 10)"""
    action_weight: float = 1.0
    """weight of the policy's action cross-entropy"""
    gamma_t: float = 1.0
    """weight of the triplet term in L_F (C-T)"""
    margin: float = 3e-5
    """triplet margin m"""
    gamma_n: float = 0.001
    """weight of the N-tuple term in L_F (C-N)"""
    consistency_units: str = "mean"
    """L_C's distance: mean (per feature, ‖·‖²/D, as L_FR) or sum (over D: the paper's eq. 10,
    D times stronger, so L_C trains the policy through the forward model)"""
    policy_net: str = "lstm"
    """the policy network: lstm (the paper's) or mlp (memoryless: one view and the goal; an
    LSTM can read the previous action off consecutive views and copy it)"""
    prev_action: str = "keep"
    """the policy's previous-action input: keep, dropout (zeroed with prev_dropout in training;
    kept at test) or none (always zero: no copy shortcut)"""
    prev_dropout: float = 0.5
    """prev_action=dropout: the chance that a training step's previous action is zeroed"""
    goal_horizon: int = 0
    """training goals: 0 = the window's last frame (the paper); K >= window = a frame h ~ U[T, K]
    steps after the window's first frame, so step t sees a goal h - t away (up to K)"""
    detach_target: bool = False
    """stop gradients through the targets phi(s_t+1) (ICM does not)"""
    stop_pairs: str = "pose"
    """how validation frame pairs are labelled near/far for the stop threshold: pose (within
    stop_m and stop_deg) or steps (1 step apart / 10+ steps apart) (learn/threshold.py)"""
    stop_m: float = 0.5
    """pose labels: pairs closer than this are near (keep it evaluate's success_m)"""
    stop_deg: float = 45.0
    """pose labels: and whose headings differ by less than this (evaluate's success_deg)"""
    stop_rule: str = "far-rate"
    """how the stop threshold is cut from the labelled pairs: far-rate or youden
    (learn/threshold.py)"""
    stop_far_rate: float = 0.01
    """far-rate: the share of far validation pairs allowed under the threshold"""
    seed: int = 0
    """seed for the split, the window order and the weights"""
    num_workers: int = 0
    """DataLoader workers (0 is fastest with frames in RAM on 2 cores)"""
    in_memory: str = "auto"
    """hold greyscale frames in RAM: auto (if they fit), always, never (read shards per window)"""
    precision: str = "32-true"
    """Lightning precision: 32-true or bf16-mixed"""
    log_every: int = 10
    """log metrics every N optimiser steps"""
    limit_train_batches: float = 1.0
    """fraction (or count, if > 1) of training batches per epoch"""
    compile: bool = False
    """torch.compile the loss computation, networks included (on CPU it needs a C compiler;
    bench/bench_fit.py measures it)"""
    reach: ReachConfig = field(default_factory=ReachConfig)
    """the reachability / local-controller stage (for the `nav` agent)"""


@dataclass(frozen=True)
class MemoryConfig:
    """The `memory` agent (navigate/memory_agent.py; not in the paper)."""

    data: str = ""
    """exploration dataset it remembers ("" = the one the checkpoint was fit on)"""
    neighbours: int = 5
    """loop closures join frames that are mutual k nearest neighbours ..."""
    closure_dist: float = 0.5
    """... with a unit feature distance under this"""
    closure_cost: float = 20.0
    """path cost of a loop closure (an action costs 1): at 2, 9 of 10 dev trials followed a
    wrong closure (about 7 % of them are wrong)"""
    goal_frames: int = 3
    """the goal is its k nearest memory frames"""
    localise: int = 3
    """a view is localised on the cheapest-to-goal of its k nearest frames"""
    replay: int = 5
    """recorded actions of a plan replayed before localising again"""
    track: int = 200
    """keep the node a plan arrived at while it is among the view's k nearest frames"""


@dataclass(frozen=True)
class NavConfig:
    """The `nav` agent (navigate/nav_agent.py, navigate/graph.py; issue 9). Tuned on dev.yaml."""

    data: str = ""
    """exploration dataset it plans on ("" = the one the checkpoint was fit on)"""
    score: str = "head"
    """what scores pairs of views: head (the checkpoint's reachability head) or feature (unit
    feature distance against the stop threshold: the ablation without the head)"""
    closures: str = "verified"
    """loop closures: verified (scored, checked over aligned neighbours) or mutual (mutual
    nearest neighbours in feature space, the memory agent's: the ablation)"""
    execute: str = "replay"
    """replay (the plan's recorded actions, `replay` at a time, re-localising at every view),
    closed (the local controller toward a waypoint, every view) or edge (the located node's
    next recorded action, every view). Chosen on dev.yaml: replay 3/10, closed 0/10, edge 0/10
    (README, the nav results)"""
    controller: str = "head"
    """the local controller: head (the reach stage's, toward the path's nodes up to the
    waypoint) or inverse (the checkpoint's inverse model toward the next node)"""
    candidates: int = 5
    """closure candidates are mutual k nearest neighbours in feature space ..."""
    closure_dist: float = 0.5
    """... closer than this unit distance"""
    min_gap: int = 10
    """frames of one segment closer than this in time are never closure candidates"""
    window: int = 2
    """closure check: the median over aligned frames -window..window around both"""
    closure_p: float = 0.5
    """a closure needs P(reachable) of its aligned pairs (median) and P(same place) of the
    pair itself at least this"""
    max_closures: int = 100000
    """keep at most the best this many closures"""
    closure_cost: float = 20.0
    """path cost of a loop closure (an action costs 1): at 2, 9 of 10 dev trials followed a
    wrong closure (about 7 % of them are wrong)"""
    goal_nodes: int = 5
    """the goal is attached to up to this many nodes (1 = the single best frame: the ablation)"""
    goal_candidates: int = 64
    """nearest frames in feature space that are scored as goal nodes"""
    localise: int = 32
    """nearest frames scored when the agent re-localises globally"""
    track: int = 12
    """nodes of the current path (and the current node) tried first when re-localising"""
    local_margin: float = 0.2
    """the location stays on the path unless a node elsewhere has P(same place) this much
    higher"""
    waypoint: int = 6
    """the waypoint is the farthest of the path's next this many nodes ..."""
    waypoint_p: float = 0.6
    """... that the head marks reachable with at least this P"""
    stop_p: float = 0.4
    """stop when P(same place) of the view and the goal is at least this ..."""
    stop_steps: int = 2
    """... on this many consecutive views ..."""
    stop_hops: float = 4.0
    """... and the located node is at most this path cost from a goal node"""
    replay: int = 5
    """execute=replay: recorded actions replayed before localising again"""


@dataclass(frozen=True)
class EvalConfig:
    episodes: str = "default"
    """episodes file: a name under configs/evaluate/episodes/ or a path to a YAML file"""
    trials: int = 5
    """trials per spawn point"""
    max_steps: int = 150
    """a trial that has not stopped after this many actions fails"""
    success_m: float = 0.5
    """a stop within this distance of the goal position ..."""
    success_deg: float = 45.0
    """... and this heading error succeeds"""
    min_path: int = 20
    """fewest actions from an episode's start into its goal region (episode check)"""
    max_path: int = 40
    """most actions from an episode's start into its goal region (episode check)"""
    min_landmark_pixels: int = 150
    """a landmark counts as visible in a view from this many pixels (overlap check)"""
    overlap: str = "forbid"
    """episode check: forbid a landmark in both the start and the goal view, or allow it"""
    jitter_m: float = 0.05
    """standard deviation of the start position jitter of a trial"""
    jitter_deg: float = 5.0
    """half-width of the uniform start heading jitter of a trial"""
    policy: str = "sample"
    """sample actions from the policy's softmax, or take the greedy argmax"""
    lstm_reset: int = 0
    """policy agents: a fresh LSTM state every this many steps (0 = never; training windows
    start from a zero state every `window` steps)"""
    after_bump: str = "keep"
    """policy agents after a blocked move: keep, forget-prev (previous action = none) or reset
    (also a fresh LSTM state)"""
    stop_threshold: float | None = None
    """stop threshold for every agent (a unit distance in (0, 2]); None keeps each checkpoint's
    calibrated one (for threshold sweeps: ``--set stop_threshold=0.7``)"""
    seed: int = 0
    """base seed; trial k of episode e uses (seed, e, k)"""
    memory: MemoryConfig = field(default_factory=MemoryConfig)
    """the `memory` agent"""
    nav: NavConfig = field(default_factory=NavConfig)
    """the `nav` agent"""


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
