"""The `nav` agent (issue 9): plan on a graph of the exploration, act closed loop.

Per trial: the goal view is attached to up to ``goal_nodes`` nodes (its nearest frames in
feature space, scored by P(same place) and checked over each node's neighbouring frames), and
every node gets its path cost to the nearest of them (Dijkstra, once).

Per view:
1. re-localise: first among the current path's next ``track`` nodes and the current node (the
   best one with P(same place) >= ``local_p``), else globally: the best-scored of the view's
   ``localise`` nearest frames;
2. stop when P(same place | view, goal) >= ``stop_p`` on ``stop_steps`` consecutive views and
   the node is at most ``stop_hops`` from a goal node;
3. plan a cheapest path from the node; the waypoint is the farthest of its next ``waypoint``
   nodes that the head marks reachable (P >= ``waypoint_p``), else the next node;
4. act: the local controller's best movement action from the view toward the waypoint.
   ``execute=replay`` (the ablation) replays the path's recorded actions instead.

After a blocked move (the bumper, as the explorer had) the path's first forward edge is marked
failed (cost inf for this trial), the costs are recomputed, and a forward action is swapped for
the controller's better turn. No pose is ever read; ``trace`` (memory indices only, the memory
agent's format) lets the evaluator explain a trial (diagnosis.py).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import torch.nn.functional as F

from vaimitate.config import NOOP, ConfigError, NavConfig
from vaimitate.data.frames import Catalog, MemoryFrames, load_catalog
from vaimitate.data.validate import DatasetError
from vaimitate.learn.fit import FitError
from vaimitate.learn.reach import unit_features
from vaimitate.learn.system import VARSystem
from vaimitate.navigate.agents import STOP, _tensor, method_name
from vaimitate.navigate.goal import attach_goal
from vaimitate.navigate.graph import build_graph
from vaimitate.navigate.memory import SAME_PLACE, TopoMemory, top_k
from vaimitate.navigate.memory_agent import memory_folder
from vaimitate.navigate.scores import SCORES, HeadScore

FORWARD = 0
FAILED = 1e6
"""cost of an edge that was tried and blocked (finite: csgraph keeps it a path, at a price)"""


class NavAgent:
    """See the module docstring."""

    def __init__(self, system: VARSystem, scorer: HeadScore, graph: TopoMemory, cfg: NavConfig):
        self.system, self.scorer, self.memory, self.cfg = system, scorer, graph, cfg
        self.name = f"{method_name(system)}+nav"
        self.u = graph.feats  # (F, D) unit features of the nodes
        self.trace: list[dict] = []
        self.cost = graph.cost.copy()

    # ---- per trial ------------------------------------------------------------------------

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        self.u_goal = self._unit(goal)
        self.goal_nodes = attach_goal(self.scorer, self.u, self.memory, self.u_goal, self.cfg)
        self.cost = self.memory.cost.copy()  # failed edges are this trial's only
        self._costs()
        self.rng, self.trace = rng, []
        self.node: int | None = None
        self.path: list[int] = []
        self.hits, self.bump, self.queue = 0, False, []

    def bumped(self) -> None:
        """The last move was blocked (called by the trial loop)."""
        self.bump = True

    # ---- per view -------------------------------------------------------------------------

    def act(self, obs: np.ndarray) -> int:
        u = self._unit(obs)
        if self.bump and self.node is not None:
            self._fail_first_forward()
        self.node = self._localise(u)
        near_goal = float(self.scorer.near(u[None], self.u_goal[None])[0]) >= self.cfg.stop_p
        self.hits = self.hits + 1 if near_goal else 0
        if self.hits >= self.cfg.stop_steps and self.to_goal[self.node] <= self.cfg.stop_hops:
            self._log([])
            return STOP
        self.path = self._walk(self.node, max(self.cfg.track, self.cfg.waypoint) + 1)
        self._log(self.path)
        action = self._choose(u)
        if self.bump and action == FORWARD:  # pushing on would be blocked again
            logits = self.scorer.action(u[None], self.u[self._waypoint(u)][None])[0]
            action = 1 if logits[1] >= logits[2] else 2
        self.bump = False
        return action

    def _choose(self, u: np.ndarray) -> int:
        if self.cfg.execute == "replay":
            if not self.queue or self.bump:
                self.queue = self._recorded(self.path)[: self.cfg.replay]
            if self.queue:
                return self.queue.pop(0)
            return int(self.rng.integers(0, 3))
        if len(self.path) < 2:  # no path from here: turn and look again
            return int(self.rng.integers(1, 3))
        logits = self.scorer.action(u[None], self.u[self._waypoint(u)][None])[0]
        logits[NOOP] = -np.inf  # a no-op never brings the waypoint closer
        return int(np.argmax(logits))

    # ---- parts ----------------------------------------------------------------------------

    def _unit(self, view: np.ndarray) -> np.ndarray:
        phi = self.system.encode(_tensor(view))
        return F.normalize(phi.float(), dim=-1)[0].cpu().numpy()

    def _costs(self) -> None:
        self.reverse = self.cost.T.tocsr()
        reverse_memory = TopoMemory(
            self.u, self.cost, self.memory.label, self.reverse, 0, self.memory.pairs
        )  # this trial's costs, the graph's edges
        self.to_goal = reverse_memory.cost_to(np.asarray(self.goal_nodes))
        self._walker = reverse_memory

    def _localise(self, u: np.ndarray) -> int:
        cfg = self.cfg
        if self.node is not None:
            local = list(dict.fromkeys([self.node, *self.path[1 : cfg.track + 1]]))
            p = self.scorer.near(np.repeat(u[None], len(local), 0), self.u[local])
            if p.max() >= cfg.local_p:
                return int(local[int(np.argmax(p))])
        found = top_k(self.u @ u, cfg.localise)
        p = self.scorer.near(np.repeat(u[None], len(found), 0), self.u[found])
        # a node without a path to the goal is no use to plan from: the best one with a path
        p = np.where(np.isfinite(self.to_goal[found]), p, p - 1.0)
        best = np.flatnonzero(p >= p.max() - 0.05)  # near-ties: the one closer to the goal
        return int(found[best[np.argmin(self.to_goal[found[best]])]])

    def _walk(self, node: int, hops: int) -> list[int]:
        """The next ``hops`` nodes of a cheapest path from ``node`` (``node`` first)."""
        return self._walker.walk(node, self.to_goal, hops)[1][: hops + 1]

    def _waypoint(self, u: np.ndarray) -> int:
        ahead = self.path[1 : self.cfg.waypoint + 1]
        if not ahead:
            return self.path[0]
        p = self.scorer.reach(np.repeat(u[None], len(ahead), 0), self.u[ahead])
        ok = np.flatnonzero(p >= self.cfg.waypoint_p)
        return int(ahead[ok[-1]]) if len(ok) else int(ahead[0])

    def _edge(self, a: int, b: int) -> int | None:
        lo, hi = self.cost.indptr[a], self.cost.indptr[a + 1]
        hit = np.flatnonzero(self.cost.indices[lo:hi] == b)
        return int(lo + hit[0]) if len(hit) else None

    def _recorded(self, path: list[int]) -> list[int]:
        out = []
        for a, b in zip(path[:-1], path[1:], strict=False):
            e = self._edge(a, b)
            if e is not None and self.memory.label[e] != SAME_PLACE:
                out.append(int(self.memory.label[e]))
        return out

    def _fail_first_forward(self) -> None:
        for a, b in zip(self.path[:-1], self.path[1:], strict=False):
            e = self._edge(a, b)
            if e is not None and self.memory.label[e] == FORWARD:
                self.cost.data[e] = FAILED
                self._costs()
                return

    def _log(self, plan: list[int]) -> None:
        self.trace.append({"node": self.node, "plan": plan, "goal_nodes": self.goal_nodes})


EXECUTE = ("closed", "replay")
CLOSURES = ("verified", "mutual")


def check_nav_config(cfg: NavConfig) -> None:
    """A ConfigError for a setting the agent cannot work with."""
    for key, valid in (("score", tuple(SCORES)), ("closures", CLOSURES), ("execute", EXECUTE)):
        if getattr(cfg, key) not in valid:
            raise ConfigError(
                f"unknown nav.{key} '{getattr(cfg, key)}' (valid: {', '.join(valid)})"
            )
    for key in (
        "candidates",
        "goal_nodes",
        "goal_candidates",
        "localise",
        "track",
        "waypoint",
        "stop_steps",
        "replay",
        "max_closures",
    ):
        if getattr(cfg, key) < 1:
            raise ConfigError(f"nav.{key} must be at least 1, got {getattr(cfg, key)}")
    for key in ("closure_p", "local_p", "waypoint_p", "stop_p"):
        if not 0 <= getattr(cfg, key) <= 1:
            raise ConfigError(f"nav.{key} must be a probability in [0, 1], got {getattr(cfg, key)}")
    if cfg.window < 0 or cfg.min_gap < 0 or cfg.closure_cost <= 0 or cfg.stop_hops < 0:
        raise ConfigError(
            "nav.window, nav.min_gap and nav.stop_hops must be >= 0 and nav.closure_cost positive"
        )


def node_features(system: VARSystem, checkpoint: Path, folder: Path, cat: Catalog) -> np.ndarray:
    """(F, D) unit features of every frame, cached beside the shards by checkpoint and data."""
    key = hashlib.sha256(Path(checkpoint).read_bytes())
    key.update(cat.fingerprint.encode())
    cache = folder / ".cache" / f"nav-features-{key.hexdigest()[:16]}.npy"
    try:
        u = np.load(cache)
        if u.shape[0] == len(cat.action) and u.dtype == np.float32:
            return u
    except (OSError, ValueError, EOFError):
        pass
    u = unit_features(system, MemoryFrames(cat, folder / ".cache").array)
    cache.parent.mkdir(exist_ok=True)
    tmp = cache.with_suffix(".tmp.npy")
    np.save(tmp, u)
    tmp.replace(cache)
    return u


def make_nav_agent(system: VARSystem, checkpoint: Path, cfg: NavConfig) -> NavAgent:
    """The agent for one checkpoint: its heads, its dataset's graph (built or cached)."""
    check_nav_config(cfg)
    heads = getattr(system, "reach_heads", None)
    if heads is None:
        raise FitError(
            f"checkpoint {checkpoint} has no reach heads (fit before the reach stage): run "
            f"`vaimitate fit --stage reach --resume {checkpoint}`"
        )
    folder = memory_folder(checkpoint, cfg)
    cat = load_catalog(folder)
    if system.data_fingerprint and cat.fingerprint != system.data_fingerprint:
        raise DatasetError(f"{folder} is not the dataset checkpoint {checkpoint} was fit on")
    u = node_features(system, checkpoint, folder, cat)
    scorer = SCORES[cfg.score](system, heads)
    return NavAgent(system, scorer, build_graph(scorer, u, cat, folder, cfg), cfg)
