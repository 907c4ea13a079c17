"""The nav agent's costs and edges: the paths to the goal, the recorded moves along a path, and
the edges a bump marks failed (a mixin of ``NavAgent``, navigate/nav_agent.py).

It reads the agent's ``memory`` (the graph: ``cost`` CSR matrix, ``label`` per edge), its
``goal_nodes`` and ``cfg.stop_nodes``, and keeps this trial's ``cost`` (a copy of the graph's
with the failed and looping edges made dearer), ``to_goal`` and ``to_stop``.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from scipy import sparse

from vaimitate.config import NavConfig
from vaimitate.navigate.memory import SAME_PLACE, TopoMemory

FORWARD = 0
FAILED = 1e6
"""cost of an edge that was tried and blocked (finite: csgraph keeps it a path, at a price)"""


class PlanEdges:
    """_costs, _walk, _edge, _moves, _next_move, _recorded, _fail_first_forward and _fail."""

    memory: TopoMemory
    cfg: NavConfig
    u: np.ndarray
    cost: sparse.csr_matrix
    goal_nodes: list[int]

    def _costs(self) -> None:
        """This trial's path costs to the goal nodes (and the stop's few) on ``cost``, anew."""
        self.reverse = self.cost.T.tocsr()
        reverse_memory = TopoMemory(
            self.u, self.cost, self.memory.label, self.reverse, 0, self.memory.pairs
        )  # this trial's costs, the graph's edges
        self.to_goal = reverse_memory.cost_to(np.asarray(self.goal_nodes))
        k = self.cfg.stop_nodes
        # the stop's hop test near the best k goal nodes only (nav.stop_nodes; 0: all of them)
        few = 0 < k < len(self.goal_nodes)
        self.to_stop = reverse_memory.cost_to(np.asarray(self.goal_nodes[:k])) if few else None
        self._walker = reverse_memory

    def _walk(self, node: int, hops: int) -> list[int]:
        """The next ``hops`` nodes of a cheapest path from ``node`` (``node`` first)."""
        return self._walker.walk(node, self.to_goal, hops)[1][: hops + 1]

    def _edge(self, a: int, b: int) -> int | None:
        lo, hi = self.cost.indptr[a], self.cost.indptr[a + 1]
        hit = np.flatnonzero(self.cost.indices[lo:hi] == b)
        return int(lo + hit[0]) if len(hit) else None

    def _moves(self, path: list[int]) -> Iterator[tuple[int, int, int]]:
        """(hop index k, edge index, action) of each recorded action along ``path`` (the hop
        path[k] -> path[k + 1]); same-place hops are skipped."""
        for k, (a, b) in enumerate(zip(path[:-1], path[1:], strict=False)):
            e = self._edge(a, b)
            if e is not None and self.memory.label[e] != SAME_PLACE:
                yield k, e, int(self.memory.label[e])

    def _next_move(self, path: list[int]) -> tuple[int, int] | None:
        """(index in ``path`` of the node the first recorded action leads to, that action),
        same-place hops before it skipped; None if the path has no action."""
        for k, _, action in self._moves(path):
            return k + 1, action
        return None

    def _recorded(self, path: list[int]) -> list[int]:
        return [action for _, _, action in self._moves(path)]

    def _fail_first_forward(self, path: list[int]) -> None:
        for _, e, action in self._moves(path):
            if action == FORWARD:
                self._fail([e])
                return

    def _fail(self, edges: list[int]) -> None:
        """Tried and blocked: these edges cost FAILED for the rest of this trial."""
        if edges:
            self.cost.data[edges] = FAILED
            self._costs()
