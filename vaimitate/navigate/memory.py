"""A topological memory of the exploration data: the graph core of the `nav` agent.

The paper's agent carries nothing but its policy. The `nav` agent (nav_agent.py, graph.py) also
keeps the exploration frames it was trained on, as a graph in the style of SPTM (Savinov et
al., 2018), and plans on it. Everything in it is learned or recorded; no pose is ever read:

- nodes: the F frames of a dataset, each as its unit feature (φ(s)/‖φ(s)‖ or the reach
  stage's embedding);
- action edges: frame i -> i+1 with the recorded action a_i (turns are also reversible, so
  i+1 -> i with the opposite turn); a no-op is a "same place" edge;
- loop closures: "same place" edges between frames of different moments; the candidates are
  mutual k-nearest neighbours in feature space closer than a unit distance
  (``neighbours.mutual_neighbours``), which graph.py then verifies (or keeps as they are:
  ``nav.closures=mutual``).

``cost_to`` gives every node's path cost to the goal's nodes (Dijkstra backwards from them);
``walk`` and ``plan`` follow a cheapest path from a node with its recorded actions.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from vaimitate.config import NOOP
from vaimitate.learn.odometry import FORWARD, LEFT

SAME_PLACE = -1
"""edge label of a loop closure or a no-op: no action to replay"""
REVERSE_TURN = (1, 2)
"""turn_right and turn_left undo each other"""
OFFSET_ACTIONS = 400
"""``offset`` follows a plan this many actions at most (the longest dev path is under 100)"""


def load_pairs(path: Path) -> np.ndarray | None:
    """Cached (E, 2) node pairs (loop closures), or None when there is no usable cache (a
    missing, truncated or damaged one is rebuilt by the caller)."""
    try:
        pairs = np.load(path)
    except (OSError, ValueError, EOFError):  # missing, truncated or not an .npy file
        return None
    ok = pairs.ndim == 2 and pairs.shape[1] == 2 and np.issubdtype(pairs.dtype, np.integer)
    if ok:
        touch(path)
    return pairs if ok else None


CACHE_KEEP = 8
"""``prune_cache`` keeps this many of one kind of cache (closures, φ, embeddings, maps): enough for
several checkpoints and settings side by side, while each change of code or checkpoint writes
a new key and the old files would otherwise pile up (15 closure caches after round 15)"""


def save_atomic(
    path: Path, array: np.ndarray | dict[str, np.ndarray], keep: int = CACHE_KEEP
) -> None:
    """``np.save`` (a dict of arrays: ``np.savez`` to a ``.npz`` path) by way of a
    per-process temporary file and a rename: an interrupted save never leaves a truncated
    cache, and two runs writing the same cache do not collide. Then the least recently used
    caches of the same kind beyond ``keep`` go (``prune_cache``)."""
    path.parent.mkdir(exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp{path.suffix}")
    if isinstance(array, dict):
        np.savez(tmp, **array)
    else:
        np.save(tmp, array)
    tmp.replace(path)
    prune_cache(path, keep)


def cache_kind(path: Path) -> str:
    """``nav-closures-<key>.npy`` -> ``nav-closures-``: the name up to its key."""
    return path.name[: path.name.rfind("-") + 1]


def touch(path: Path) -> None:
    """Mark a cache as used now (its mtime), so ``prune_cache`` keeps it; best effort."""
    try:
        os.utime(path)
    except OSError:
        pass


def prune_cache(path: Path, keep: int) -> list[Path]:
    """Delete the caches of ``path``'s kind in its folder beyond the ``keep`` most recently
    used (by mtime; ``path`` itself always stays). Returns the deleted paths."""
    kind = cache_kind(path)
    if not kind or keep <= 0:
        return []
    others = path.parent.glob(f"{kind}*{path.suffix}")
    others = [q for q in others if q != path and ".tmp." not in q.name]
    others = [q for q in others if cache_kind(q) == kind]
    # newest first; a file another run deleted meanwhile sorts last and is skipped
    others.sort(key=lambda q: q.stat().st_mtime if q.exists() else 0.0, reverse=True)
    gone = []
    for q in others[keep - 1 :]:
        try:
            q.unlink()
            gone.append(q)
        except OSError:  # deleted by another run, or read-only data: leave it
            pass
    return gone


def top_k(sim: np.ndarray, k: int) -> np.ndarray:
    """sim: (F,) similarities -> (k,) indices of the largest, largest first."""
    top = np.argpartition(-sim, k)[:k] if k < len(sim) else np.arange(len(sim))
    return top[np.argsort(-sim[top])]


@dataclass
class TopoMemory:
    """The graph as a sparse (F, F) matrix of edge costs, each edge's action beside it, and the
    reversed graph for the search from the goal (built once, used every trial)."""

    feats: np.ndarray
    """(F, D) unit features"""
    cost: sparse.csr_matrix
    """(F, F): cost[i, j] of the edge i -> j (1 for an action, ``closure_cost`` for a closure)"""
    label: np.ndarray
    """(E,) the action along each edge, aligned with ``cost.data``; SAME_PLACE for none"""
    reverse: sparse.csr_matrix
    """``cost`` transposed: Dijkstra from the goals walks the edges backwards"""
    closures: int
    """how many loop-closure pairs"""
    pairs: np.ndarray
    """(E, 2) the loop-closure pairs i < j (the evaluator checks them against recorded poses)"""
    source: Path | None = None
    """the dataset folder of the frames; the agent never opens it (only the evaluator does)"""
    segment: np.ndarray | None = None
    """(F,) the recorded segment of each frame (the nav agent checks a goal node's neighbours)"""

    @classmethod
    def build(
        cls,
        feats: np.ndarray,
        action: np.ndarray,
        pairs: np.ndarray,
        closure_cost: float = 20.0,
        source: Path | None = None,
    ) -> TopoMemory:
        """feats: (F, D) unit, action: (F,) int with -1 at segment ends, pairs: (E, 2) loop
        closures (``mutual_neighbours``), source: the dataset folder they came from.

        A closure costs more than an action because "the same place" is approximate (median
        0.14 m, but a tenth of them are 0.4 m or more apart for Ours-C-N): at cost 1 the planner
        chains closures and skips the real moves; at 4 it still oscillated between two plans."""
        n = len(feats)
        step = np.flatnonzero(action >= 0)
        moves = np.where(action[step] == NOOP, SAME_PLACE, action[step])
        turns = step[np.isin(action[step], list(REVERSE_TURN))]
        back = np.where(action[turns] == 1, 2, 1)
        src = np.concatenate([step, turns + 1, pairs[:, 0], pairs[:, 1]])
        dst = np.concatenate([step + 1, turns, pairs[:, 1], pairs[:, 0]])
        label = np.concatenate([moves, back, np.full(2 * len(pairs), SAME_PLACE)])
        weight = np.where(label == SAME_PLACE, closure_cost, 1.0)
        weight[: len(step)][moves == SAME_PLACE] = 1.0  # a recorded no-op is exact
        # duplicates (a closure along an action edge) keep the cheapest; csr would sum them
        order = np.lexsort((weight, dst, src))
        src, dst, label, weight = src[order], dst[order], label[order], weight[order]
        first = np.r_[True, (np.diff(src) != 0) | (np.diff(dst) != 0)]
        src, dst, label, weight = src[first], dst[first], label[first], weight[first]
        # rows given by indptr over the sorted edges, so cost.data keeps this order (and label)
        indptr = np.searchsorted(src, np.arange(n + 1))
        cost = sparse.csr_matrix((weight, dst, indptr), shape=(n, n))
        pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
        return cls(feats, cost, label.astype(np.int64), cost.T.tocsr(), len(pairs), pairs, source)

    def cost_to(self, goals: np.ndarray) -> np.ndarray:
        """goals: (g,) node indices -> (F,) cheapest path cost from each node to any goal
        (inf where there is none): Dijkstra from the goals over the reversed edges."""
        return csgraph.dijkstra(self.reverse, indices=np.unique(goals), min_only=True)

    def plan(self, node: int, to_goal: np.ndarray, max_actions: int) -> list[tuple[int, int]]:
        """Up to ``max_actions`` (action, node reached) steps of a cheapest path from ``node``
        toward the goal; same-place edges are followed without an action. Empty if no path."""
        return self.walk(node, to_goal, max_actions)[0]

    def walk(
        self, node: int, to_goal: np.ndarray, max_actions: int
    ) -> tuple[list[tuple[int, int]], list[int]]:
        """``plan``'s steps and every node the path visits, ``node`` first and same-place hops
        included (a loop closure shows there as two consecutive nodes; the steps hide it)."""
        steps: list[tuple[int, int]] = []
        visited = [int(node)]
        for _ in range(4 * max_actions):  # bounds the same-place hops in between
            if len(steps) == max_actions or to_goal[node] == 0 or np.isinf(to_goal[node]):
                break
            lo, hi = self.cost.indptr[node], self.cost.indptr[node + 1]
            nbrs = self.cost.indices[lo:hi]
            if len(nbrs) == 0:
                break
            best = int(np.argmin(self.cost.data[lo:hi] + to_goal[nbrs]))
            label = int(self.label[lo + best])
            node = int(nbrs[best])
            visited.append(node)
            if label != SAME_PLACE:
                steps.append((label, node))
        return steps, visited

    def offset(
        self, node: int, to_goal: np.ndarray, step_m: float, turn_deg: float
    ) -> tuple[float, float, float]:
        """The end of ``walk`` from ``node`` (a goal node) as (x ahead, y left, yaw rad) in the
        frame of ``node``, composed from the recorded motion of every edge on the way: a forward
        action moves ``step_m``, a turn turns ``turn_deg`` (action 1 right, 2 left), a no-op or a
        loop closure does nothing. Exact along one segment; across a closure it is off by the
        closure's own error (the two frames show the same place, not the same pose). Infinite
        when the walk ends before a goal node."""
        steps, visited = self.walk(node, to_goal, OFFSET_ACTIONS)
        if to_goal[visited[-1]] != 0:  # no path to a goal node (or longer than the bound)
            return float("inf"), float("inf"), 0.0
        x = y = yaw = 0.0
        turn = np.radians(turn_deg)
        for label, _ in steps:  # the recorded actions only: same-place hops move nothing
            if label == FORWARD:
                x, y = x + step_m * np.cos(yaw), y + step_m * np.sin(yaw)
            elif label in REVERSE_TURN:
                yaw += turn if label == LEFT else -turn
        return float(x), float(y), float(yaw)
