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


def attach_goal(
    scorer: HeadScore, u: np.ndarray, graph: TopoMemory, u_goal: np.ndarray, cfg: NavConfig
) -> list[int]:
    """u: (F, D) node features, u_goal: (D,) -> the goal's nodes, best first (at least one)."""
    found = top_k(u @ u_goal, cfg.goal_candidates)
    direct = scorer.near(u[found], np.repeat(u_goal[None], len(found), 0))
    if graph.segment is not None and cfg.window > 0:
        score = np.minimum(
            direct, neighbour_score(scorer, u, graph.segment, found, u_goal, cfg.window)
        )
    else:
        score = direct
    order = np.argsort(-score, kind="stable")[: cfg.goal_nodes]
    return [int(g) for g in found[order]]
