"""The topological graph of the exploration, and one trial's costs on it.

As in SPTM (Savinov et al., 2018), the nodes are the F exploration frames (their unit
features), and the edges are what the robot did or what the head says:

- action edges: frame i -> i+1 with the recorded action a_i (a turn also i+1 -> i with the
  opposite turn: the two undo each other); a recorded no-op is a "same place" edge of cost 1;
- loop closures: "same place" edges both ways between frames of different moments
  (closures.py), cost ``graph.closure_cost``: "the same place" is approximate, and at cost 1
  the planner chained closures and skipped the real moves.

Nothing here reads a pose. ``TrialCosts`` is one trial's copy of the costs: edges a bump
blocked cost ``FAILED``, a node the agent keeps replanning from gets dearer edges, and every
node's path cost to the goal's nodes (Dijkstra backwards from them) follows.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from vaimitate.config import FORWARD, NOOP

SAME_PLACE = -1
"""edge label of a loop closure or a no-op: no action to replay"""
REVERSE_TURN = (1, 2)
"""turn_right and turn_left undo each other"""
FAILED = 1e6
"""cost of an edge that was tried and blocked (finite: Dijkstra keeps it a path, at a price)"""
LOOP_PENALTY = 5.0
"""added to a node's edges each time the agent replans from it a third time or more"""


def top_k(sim: np.ndarray, k: int) -> np.ndarray:
    """sim: (F,) similarities -> (k,) indices of the largest, largest first."""
    top = np.argpartition(-sim, k)[:k] if k < len(sim) else np.arange(len(sim))
    return top[np.argsort(-sim[top])]


@dataclass
class TopoMemory:
    """The graph as a sparse (F, F) matrix of edge costs, each edge's action beside it."""

    feats: np.ndarray
    """(F, D) unit features"""
    cost: sparse.csr_matrix
    """(F, F): cost[i, j] of the edge i -> j"""
    label: np.ndarray
    """(E,) the action along each edge, aligned with ``cost.data``; SAME_PLACE for none"""
    pairs: np.ndarray
    """(C, 2) the loop-closure pairs i < j (the evaluator checks them against recorded poses)"""
    segment: np.ndarray
    """(F,) the recorded segment of each frame"""
    source: Path | None = None
    """the dataset folder of the frames; the agent never opens it (only the evaluator does)"""

    @classmethod
    def build(
        cls,
        feats: np.ndarray,
        action: np.ndarray,
        segment: np.ndarray,
        pairs: np.ndarray,
        closure_cost: float,
        source: Path | None = None,
    ) -> TopoMemory:
        """feats: (F, D) unit, action: (F,) int with -1 at segment ends, segment: (F,),
        pairs: (C, 2) loop closures."""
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
        return cls(feats, cost, label.astype(np.int64), pairs, segment, source)


class TrialCosts:
    """One trial's edge costs and every node's path cost to the goal's nodes."""

    def __init__(self, memory: TopoMemory, goal_nodes: list[int]):
        self.memory, self.goal_nodes = memory, goal_nodes
        self.cost = memory.cost.copy()  # failed and looping edges are this trial's only
        self.visits: dict[int, int] = {}  # replans from each node
        self._update()

    def _update(self) -> None:
        """The path costs to the goal nodes on today's ``cost``, anew."""
        reverse = self.cost.T.tocsr()
        self.to_goal = csgraph.dijkstra(reverse, indices=np.unique(self.goal_nodes), min_only=True)

    def walk(self, node: int, hops: int) -> list[int]:
        """The next ``hops`` nodes of a cheapest path from ``node`` (``node`` first; a loop
        closure shows as two consecutive nodes)."""
        visited, steps, to_goal = [int(node)], 0, self.to_goal
        for _ in range(4 * hops):  # bounds the same-place hops in between
            if steps == hops or to_goal[node] == 0 or np.isinf(to_goal[node]):
                break
            lo, hi = self.cost.indptr[node], self.cost.indptr[node + 1]
            nbrs = self.cost.indices[lo:hi]
            if len(nbrs) == 0:
                break
            best = int(np.argmin(self.cost.data[lo:hi] + to_goal[nbrs]))
            node = int(nbrs[best])
            visited.append(node)
            steps += int(self.memory.label[lo + best] != SAME_PLACE)
        return visited[: hops + 1]

    def edge(self, a: int, b: int) -> int | None:
        """The index of the edge a -> b in ``cost.data`` (and ``memory.label``), None if none."""
        lo, hi = self.cost.indptr[a], self.cost.indptr[a + 1]
        hit = np.flatnonzero(self.cost.indices[lo:hi] == b)
        return int(lo + hit[0]) if len(hit) else None

    def moves(self, path: list[int]) -> Iterator[tuple[int, int, int]]:
        """(hop index k, edge index, action) of each recorded action along ``path`` (the hop
        path[k] -> path[k + 1]); same-place hops are skipped."""
        for k, (a, b) in enumerate(zip(path[:-1], path[1:], strict=False)):
            e = self.edge(a, b)
            if e is not None and self.memory.label[e] != SAME_PLACE:
                yield k, e, int(self.memory.label[e])

    def next_move(self, path: list[int]) -> tuple[int, int] | None:
        """(index in ``path`` of the node the first recorded action leads to, that action);
        None if the path has no action."""
        for k, _, action in self.moves(path):
            return k + 1, action
        return None

    def fail(self, edges: list[int]) -> None:
        """Tried and blocked: these edges cost FAILED for the rest of this trial."""
        if edges:
            self.cost.data[edges] = FAILED
            self._update()

    def fail_first_forward(self, path: list[int]) -> None:
        for _, e, action in self.moves(path):
            if action == FORWARD:
                self.fail([e])
                return

    def replanned_from(self, node: int) -> None:
        """Count a replan from ``node``. Planned from there twice and back again is a loop
        (dev: a right turn, a closure, a left turn): its edges cost more, so the next plan
        leaves by another way."""
        self.visits[node] = self.visits.get(node, 0) + 1
        if self.visits[node] > 2:
            lo, hi = self.cost.indptr[node], self.cost.indptr[node + 1]
            self.cost.data[lo:hi] += LOOP_PENALTY
            self._update()
