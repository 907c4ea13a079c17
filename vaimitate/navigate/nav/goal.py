"""The goal view on the graph: the frames it is attached to, and its place on the map.

A single frame is a brittle goal: its best match may be a look-alike elsewhere in the room,
and then every plan leads there. The goal is attached to up to ``goal.nodes`` frames instead.
The candidates are the ``CANDIDATES`` frames nearest it in feature space; each scores
min(P(same place | frame, goal), the median P(reachable | frame + o, goal) over its aligned
neighbours, closures.py ``aligned``): a look-alike's neighbours do not lead to the goal.
"""

from __future__ import annotations

import numpy as np

from vaimitate.config import NavConfig
from vaimitate.navigate.nav.closures import aligned
from vaimitate.navigate.nav.scores import HeadScore
from vaimitate.navigate.nav.topo import top_k

CANDIDATES = 64
"""nearest frames in feature space scored as the goal's nodes"""


def neighbour_score(
    scorer: HeadScore,
    u: np.ndarray,
    segment: np.ndarray,
    nodes: np.ndarray,
    u_goal: np.ndarray,
    window: int,
) -> np.ndarray:
    """nodes: (n,) -> (n,) median P(reachable | node + o, goal) over the aligned neighbours."""
    at, ok = aligned(segment, nodes, window)
    scores = np.full(at.shape, np.nan, np.float32)
    for c in range(at.shape[1]):  # one offset at a time: the head's batches as they were chosen
        rows = ok[:, c]
        if rows.any():
            goal = np.repeat(u_goal[None], int(rows.sum()), 0)
            scores[rows, c] = scorer.reach(u[at[rows, c]], goal)
    return np.nanmedian(scores, axis=1)


def attach_goal(
    scorer: HeadScore, u: np.ndarray, segment: np.ndarray, u_goal: np.ndarray, cfg: NavConfig
) -> list[int]:
    """u: (F, D) node features, u_goal: (D,) -> the goal's nodes, best first (at least one)."""
    found = top_k(u @ u_goal, CANDIDATES)
    score = scorer.near(u[found], np.repeat(u_goal[None], len(found), 0))
    if cfg.graph.window > 0:
        score = np.minimum(
            score, neighbour_score(scorer, u, segment, found, u_goal, cfg.graph.window)
        )
    order = np.argsort(-score, kind="stable")
    return [int(g) for g in found[order][: cfg.goal.nodes]]


def goal_place(pose: np.ndarray, part: np.ndarray, goal_nodes: list[int]) -> np.ndarray:
    """pose: (F, 3) the metric map, part: (F,) its connected sets -> (3,) the goal's map pose:
    the median position of the goal nodes on the best one's set, and the best one's heading.
    The drive, homing, arrival and the veto all read this one place, so they agree on it."""
    nodes = np.asarray(goal_nodes)
    same = nodes[part[nodes] == part[nodes[0]]]
    return np.r_[np.median(pose[same, :2], axis=0), pose[nodes[0], 2]]
