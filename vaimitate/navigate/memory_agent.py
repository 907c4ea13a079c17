"""The `memory` agent: a checkpoint's features and a topological memory of its exploration data.

Not the paper's method, and not in its Table IV: an extra row that asks what the learned φ is
worth when the agent may also keep the exploration it learned from (SPTM-style, ``memory.py``).
Per trial, the goal view is matched to its nearest memory frames and every frame gets its path
cost to them. Then the agent localises its view, replays the first ``replay`` recorded actions
of a cheapest path, and localises again. While the view still ranks the node the plan arrived
at among its ``track`` nearest frames, the agent trusts the plan over a fresh match (a match
alone is often a look-alike elsewhere; trusting it made the agent oscillate between two).

It stops by the shared rule (the checkpoint's threshold) or when it is localised on a goal
frame. A forward move that left the view unchanged was blocked: it turns at random instead.

What it did is kept in ``trace``, one entry per ``act`` call (per view), as memory indices only:
``{"node": the node it believed it was at (None when it had none), "plan": the nodes of the path
it planned at this view, same-place hops included ([] when it replayed or stopped),
"goal_nodes": the goal's matched nodes}``. The evaluator explains a trial from it
(``diagnosis.py``, which may read poses); the agent itself never sees one.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
import yaml

from vaimitate.config import ConfigError, MemoryConfig
from vaimitate.data.frames import Catalog, MemoryFrames, load_catalog
from vaimitate.data.validate import DatasetError
from vaimitate.learn.reach import unit_features
from vaimitate.learn.system import VARSystem
from vaimitate.navigate.agents import STOP, Stopper, _tensor, method_name
from vaimitate.navigate.memory import TopoMemory, load_pairs, mutual_neighbours, top_k


def check_memory_config(cfg: MemoryConfig) -> None:
    """A ConfigError for a setting the agent cannot work with."""
    for key in ("neighbours", "goal_frames", "localise", "replay", "track"):
        if getattr(cfg, key) < 1:
            raise ConfigError(f"memory.{key} must be at least 1, got {getattr(cfg, key)}")
    if cfg.closure_cost <= 0:
        raise ConfigError(f"memory.closure_cost must be positive, got {cfg.closure_cost}")


def memory_folder(checkpoint: Path, cfg: MemoryConfig) -> Path:
    """``cfg.data``, or the dataset the checkpoint was fit on (its run's config.yaml)."""
    if cfg.data:
        return Path(cfg.data)
    run_config = checkpoint.resolve().parent.parent / "config.yaml"
    if run_config.is_file():
        data = (yaml.safe_load(run_config.read_text()) or {}).get("data")
        if data:
            return Path(data)
    raise DatasetError(
        f"the memory agent needs exploration data: {checkpoint} has no run "
        "config.yaml naming its dataset; pass --set memory.data=DIR"
    )


def build_memory(system: VARSystem, folder: Path, cfg: MemoryConfig) -> TopoMemory:
    """The graph of ``folder``'s frames under ``system``'s features; the loop closures (the
    slow part: F² similarities) are cached next to the shards, keyed by the features."""
    cat: Catalog = load_catalog(folder)
    if system.env is not None and json.dumps(cat.env, sort_keys=True) != json.dumps(
        system.env, sort_keys=True
    ):
        raise DatasetError(f"{folder} was collected in another environment than the checkpoint")
    frames = MemoryFrames(cat, folder / ".cache").array
    feats = unit_features(system, frames)
    key = hashlib.sha256(feats.tobytes())
    key.update(f"{cfg.neighbours}:{cfg.closure_dist}".encode())
    cache = folder / ".cache" / f"closures-{key.hexdigest()[:16]}.npy"
    pairs = load_pairs(cache)
    if pairs is None:
        pairs = mutual_neighbours(feats, cat.segment, cfg.neighbours, cfg.closure_dist, min_gap=10)
        cache.parent.mkdir(exist_ok=True)
        tmp = cache.with_suffix(".tmp.npy")
        np.save(tmp, pairs)
        tmp.replace(cache)  # atomic: an interrupted save never leaves a truncated cache
    return TopoMemory.build(feats, cat.action, pairs, cfg.closure_cost, source=folder)


class MemoryAgent:
    """Plans on a ``TopoMemory`` with a checkpoint's features (see the module docstring)."""

    def __init__(self, system: VARSystem, memory: TopoMemory, cfg: MemoryConfig):
        self.system, self.memory, self.cfg = system, memory, cfg
        self.name = f"{method_name(system)}+memory"
        self.stopper = Stopper(system)
        self.rng = np.random.default_rng(0)
        self.to_goal = np.zeros(0)
        self.goal_nodes: list[int] = []
        self.trace: list[dict] = []
        self.queue: list[tuple[int, int]] = []
        self.node: int | None = None
        self.last_view: np.ndarray | None = None
        self.last_action = -1

    def _unit(self, phi: torch.Tensor) -> np.ndarray:
        return F.normalize(phi.float(), dim=-1)[0].cpu().numpy()

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        self.stopper.reset(goal)
        goals = self.memory.nearest(self._unit(self.stopper.phi_goal), self.cfg.goal_frames)
        self.to_goal = self.memory.cost_to(goals)
        self.goal_nodes, self.trace = [int(g) for g in goals], []
        self.rng, self.queue, self.node = rng, [], None
        self.last_view, self.last_action = None, -1

    def _localise(self, unit: np.ndarray, blocked: bool) -> int:
        sim = self.memory.feats @ unit
        if self.node is not None and not blocked and (sim > sim[self.node]).sum() < self.cfg.track:
            return self.node
        found = top_k(sim, self.cfg.localise)
        return int(found[np.argmin(self.to_goal[found])])

    def _log(self, node: int | None, plan: list[int]) -> None:
        self.trace.append({"node": node, "plan": plan, "goal_nodes": self.goal_nodes})

    def act(self, obs: np.ndarray) -> int:
        phi = self.system.encode(_tensor(obs))
        if self.stopper(phi):
            self._log(self.node, [])
            return STOP
        blocked = (
            self.last_action == 0
            and self.last_view is not None
            and np.array_equal(obs, self.last_view)
        )
        if blocked:
            self.queue = []
        believed, path = self.node, []  # replaying: where the last action should have led
        if not self.queue:
            node = self._localise(self._unit(phi), blocked)
            believed = node
            if self.to_goal[node] == 0:
                self._log(node, [])
                return STOP
            self.queue, path = self.memory.walk(node, self.to_goal, self.cfg.replay)
        self._log(believed, path)
        if self.queue:
            action, self.node = self.queue.pop(0)
        else:  # no path from here: wander and look again
            action, self.node = int(self.rng.integers(0, 3)), None
        if blocked and action == 0:
            action, self.queue, self.node = int(self.rng.integers(1, 3)), [], None
        self.last_view, self.last_action = obs, action
        return action
