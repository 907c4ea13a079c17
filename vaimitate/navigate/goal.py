"""Attaching the goal view to graph nodes (the `nav` agent; issue 9, part 5).

A single frame is a brittle goal: its best match may be a look-alike elsewhere in the room,
and then every plan leads there. The goal is attached to up to ``goal_nodes`` nodes instead.
Candidates are the ``goal_candidates`` frames nearest to it in feature space; each is scored by
min(P(same place | node, goal), median over its aligned neighbours node + o, o in
-window..window of its segment, of P(reachable | node + o, goal)): a look-alike's neighbours
do not lead to the goal. The planner goes to the nearest of the kept nodes.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from vaimitate.config import NavConfig
from vaimitate.navigate.memory import TopoMemory, top_k
from vaimitate.navigate.scores import HeadScore


def neighbour_score(
    scorer: HeadScore,
    u: np.ndarray,
    segment: np.ndarray,
    nodes: np.ndarray,
    u_goal: np.ndarray,
    window: int,
) -> np.ndarray:
    """nodes: (n,) -> (n,) median P(reachable | node + o, goal) over the offsets that stay in
    the node's segment (o = 0 always does)."""
    n = len(u)
    scores = np.full((len(nodes), 2 * window + 1), np.nan, np.float32)
    for c, o in enumerate(range(-window, window + 1)):
        at = nodes + o
        ok = (at >= 0) & (at < n)
        ok[ok] &= segment[at[ok]] == segment[nodes[ok]]
        if ok.any():
            goal = np.repeat(u_goal[None], int(ok.sum()), 0)
            scores[ok, c] = scorer.reach(u[at[ok]], goal)
    return np.nanmedian(scores, axis=1)


def goal_scores(
    scorer: HeadScore, u: np.ndarray, graph: TopoMemory, u_goal: np.ndarray, cfg: NavConfig
) -> tuple[np.ndarray, np.ndarray]:
    """u: (F, D) node features, u_goal: (D,) -> (K,) the ``goal_candidates`` nearest nodes and
    (K,) their goal scores, best first."""
    found = top_k(u @ u_goal, cfg.goal_candidates)
    direct = scorer.near(u[found], np.repeat(u_goal[None], len(found), 0))
    if graph.segment is not None and cfg.window > 0:
        score = np.minimum(
            direct, neighbour_score(scorer, u, graph.segment, found, u_goal, cfg.window)
        )
    else:
        score = direct
    order = np.argsort(-score, kind="stable")
    return found[order], score[order]


def same_place(cost: sparse.csr_matrix, nodes: np.ndarray, radius: float) -> np.ndarray:
    """nodes: (K,) -> (K, K) bool: within ``radius`` path cost of each other, either way. The
    graph's edges are recorded actions and verified closures, so two frames a short path apart
    show one place, whatever the head thinks of them; a look-alike elsewhere is far."""
    dist = csgraph.dijkstra(cost, indices=nodes, limit=radius)[:, nodes]  # (K, K) i -> j
    return (dist <= radius) | (dist.T <= radius)


def attach_goal(
    scorer: HeadScore, u: np.ndarray, graph: TopoMemory, u_goal: np.ndarray, cfg: NavConfig
) -> list[int]:
    """u: (F, D) node features, u_goal: (D,) -> the goal's nodes, best first (at least one).

    ``goal_vote`` > 0: each of the best ``goal_vote_k`` candidates gets the summed score of the
    candidates within ``goal_vote`` path cost of it (``same_place``), and the goal's nodes are
    the winner and those candidates, best first: one place, the one most candidates agree on."""
    found, score = goal_scores(scorer, u, graph, u_goal, cfg)
    if cfg.goal_vote <= 0:
        return [int(g) for g in found[: cfg.goal_nodes]]
    k = min(cfg.goal_vote_k, len(found))
    nodes = found[:k]
    near = same_place(graph.cost, nodes, cfg.goal_vote)
    votes = near.astype(np.float64) @ score[:k].astype(np.float64)  # (K,) each one's support
    win = int(np.argmax(votes))  # the first of equals: the best-scored
    order = [win] + [i for i in np.flatnonzero(near[win]) if i != win]
    return [int(nodes[i]) for i in order[: cfg.goal_nodes]]
