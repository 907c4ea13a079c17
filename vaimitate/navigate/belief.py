"""A histogram filter over the graph's nodes: where the robot is, as a belief, not one guess.

The tracking localiser (nav_agent.py) picks one node per view. On dev it flipped: turning in
place near a wall, views at neighbouring headings matched nodes 6 m apart, every flip brought a
new plan, and the agent turned left and right for 100 steps (scripts/probes/trace_trial.py).
A filter keeps the hypotheses and lets the actions taken carry them, as a Markov localiser does
(Fox, Burgard and Thrun, 1999), on the graph SPTM plans on. Per action, then per view:

1. predict: a share ``spread`` of each node's belief moves to its loop-closure neighbours (the
   same place, recorded at another time, where the graph may know the action just taken),
   then every node's belief moves along its edge labelled with the action (``successors``).
   A node with no such edge keeps ``stay`` of its belief: the graph does not know where the
   action led from there. A no-op moves nothing; a blocked move (bump) moves nothing;
2. update: the belief is multiplied by the view's likelihood: ``floor`` + P(same place) from
   the head on the view's ``top`` nearest nodes in feature space, ``floor`` elsewhere, then a
   share ``reseed`` of the posterior is taken from the likelihood alone, so a robot whose
   belief went wrong (a kidnap, a wrong closure) is found again.

The belief is a dense (F,) vector: every step is a few O(F) numpy passes (well under 1 ms for
70K nodes), and the head scores ``top`` pairs.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from vaimitate.config import NOOP
from vaimitate.navigate.memory import SAME_PLACE, TopoMemory, top_k

MOVES = (0, 1, 2)
"""forward, turn_right, turn_left: the actions with a successor"""


def successors(graph: TopoMemory) -> np.ndarray:
    """(3, F) node reached from each node by each movement action along a graph edge (-1
    where there is none). Recorded edges come first: a turn's reverse edge fills a gap only."""
    n = len(graph.feats)
    succ = np.full((len(MOVES), n), -1, np.int64)
    src = np.repeat(np.arange(n), np.diff(graph.cost.indptr))
    dst, label = graph.cost.indices, graph.label
    recorded = dst == src + 1  # i -> i + 1 with the recorded action; the rest are reversals
    for first in (False, True):  # reversals written first, recorded edges overwrite them
        for a in MOVES:
            e = (label == a) & (recorded == first)
            succ[a, src[e]] = dst[e]
    return succ


def closure_matrix(graph: TopoMemory) -> sparse.csr_matrix:
    """(F, F) row-stochastic spread over each node's loop closures (identity where none)."""
    n = len(graph.feats)
    p = np.asarray(graph.pairs, np.int64).reshape(-1, 2)
    rows, cols = np.r_[p[:, 0], p[:, 1]], np.r_[p[:, 1], p[:, 0]]
    degree = np.bincount(rows, minlength=n).astype(np.float64)
    lonely = np.flatnonzero(degree == 0)
    rows, cols = np.r_[rows, lonely], np.r_[cols, lonely]
    w = 1.0 / np.maximum(degree, 1)[rows]
    return sparse.csr_matrix((w, (rows, cols)), shape=(n, n))


class BeliefFilter:
    """See the module docstring; ``belief`` is (F,), summing to 1."""

    def __init__(
        self,
        graph: TopoMemory,
        spread: float,
        stay: float,
        floor: float,
        reseed: float,
        top: int,
    ):
        self.graph, self.top = graph, top
        self.spread, self.stay, self.floor, self.reseed = spread, stay, floor, reseed
        self.succ = successors(graph)
        self.closure_t = closure_matrix(graph).T.tocsr()  # belief @ C == C.T @ belief
        self.belief = np.full(len(graph.feats), 1.0 / len(graph.feats))

    def reset(self) -> None:
        self.belief[:] = 1.0 / len(self.belief)

    def predict(
        self, action: int, moved: bool = True, routed: tuple[np.ndarray, np.ndarray] | None = None
    ) -> None:
        """The belief after ``action`` (``moved`` False: blocked, the robot stayed). routed:
        (R,) nodes and (R,) the nodes their plans reached with this action (across a loop
        closure, maybe): their belief goes there whole, as the plan assumed it would, and the
        view decides. Without it, a plan that turns right across a closure whose frames are
        30 degrees apart walks back left from the node the turn reached (dev episode A)."""
        if action == NOOP or not moved:
            return
        b = self.belief.copy()
        carried = None
        if routed is not None and len(routed[0]):
            carried = b[routed[0]].copy()
            b[routed[0]] = 0.0
        b = (1 - self.spread) * b + self.spread * (self.closure_t @ b)
        s = self.succ[action]
        out = np.zeros_like(b)
        ok = s >= 0
        np.add.at(out, s[ok], b[ok])
        out[~ok] += self.stay * b[~ok]
        if carried is not None:
            np.add.at(out, routed[1], carried)
        self.belief = out / max(out.sum(), 1e-300)

    def update(self, scores_near, u: np.ndarray) -> np.ndarray:
        """Weigh the belief by the view's likelihood; u: (D,) the view's unit feature,
        scores_near: the head's P(same place) on ((N, D), (N, D)). Returns the scored nodes."""
        nodes = top_k(self.graph.feats @ u, self.top)
        lik = np.full(len(self.belief), self.floor)
        lik[nodes] += scores_near(np.repeat(u[None], len(nodes), 0), self.graph.feats[nodes])
        post = self.belief * lik
        post /= max(post.sum(), 1e-300)
        seed = np.zeros_like(lik)
        seed[nodes] = lik[nodes] - self.floor
        seed /= max(seed.sum(), 1e-300)
        self.belief = (1 - self.reseed) * post + self.reseed * seed
        return nodes

    def best(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The k most believed nodes, most first, and their belief."""
        nodes = top_k(self.belief, k)
        return nodes, self.belief[nodes]


def first_actions(
    graph: TopoMemory, cost: sparse.csr_matrix, to_goal: np.ndarray, nodes: np.ndarray
) -> list[tuple[int, int] | None]:
    """Per node, (the first movement action of its cheapest path to the goal, that edge's
    index in ``cost.data``), same-place hops followed first; None where there is no path or
    the node is a goal node. ``cost`` is the trial's (failed edges included)."""
    out: list[tuple[int, int] | None] = []
    for node in nodes:
        step = None
        for _ in range(16):  # a path's same-place hops before its first action are few
            if to_goal[node] == 0 or np.isinf(to_goal[node]):
                break
            lo, hi = cost.indptr[node], cost.indptr[node + 1]
            if hi == lo:
                break
            best = lo + int(np.argmin(cost.data[lo:hi] + to_goal[cost.indices[lo:hi]]))
            if graph.label[best] != SAME_PLACE:
                step = (int(graph.label[best]), best)
                break
            node = int(cost.indices[best])
        out.append(step)
    return out
