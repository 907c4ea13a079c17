"""Loop closures of the exploration graph, found as SPTM finds them, with its sequence check.

1. candidates: pairs of frames that are mutual ``graph.candidates`` nearest neighbours in
   unit feature space under ``graph.closure_dist`` (neighbours.py; frames of one segment
   fewer than ``MIN_GAP`` apart left out). Every second frame's 8 nearest instead were 73 %
   right against 93 % (docs/nav-study.md);
2. score: P(same place) of the pair, both orders averaged (the head reads i before j);
3. verify: the median, over offsets o in -window..window, of P(reachable) of the aligned pair
   (i + o, j + o) inside both segments (``aligned``). A true closure's neighbours are at most
   2|o| actions apart, so reachable; a look-alike's are not;
4. keep the best ``graph.max_closures`` whose score and verified median are both at least
   ``same_p``, at most ``graph.closures_per_frame`` at one frame: the best-scored closures
   crowd into distinctive places, and a place needs one closure, not twenty.

``closures=mutual`` keeps step 1 alone (the ablation).
"""

from __future__ import annotations

import numpy as np

from vaimitate.config import NavConfig
from vaimitate.navigate.nav.neighbours import mutual_neighbours
from vaimitate.navigate.nav.scores import HeadScore

MIN_GAP = 10
"""frames of one segment closer than this in time are never closure candidates"""


def aligned(segment: np.ndarray, frames: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """frames: (N,) -> (N, 2 window + 1) the frames at offsets -window..window and a mask of
    those inside the frame's own segment (offset 0 always is): the aligned neighbours whose
    median score the closure check and the goal's nodes both read."""
    at = frames[:, None] + np.arange(-window, window + 1)
    ok = (at >= 0) & (at < len(segment))
    ok[ok] &= segment[at[ok]] == segment[np.broadcast_to(frames[:, None], at.shape)[ok]]
    return at, ok


def near_and_offset_scores(
    scorer: HeadScore, u: np.ndarray, segment: np.ndarray, pairs: np.ndarray, window: int
) -> tuple[np.ndarray, np.ndarray]:
    """(C, 2) pairs -> (C, 2 window + 1) P(reachable) of the aligned pairs (NaN outside a
    segment) and (C,) P(same place) of the pairs themselves, from one pass of the head. The
    candidates come in runs along a revisit, so most aligned pairs recur at other offsets of
    other candidates: each distinct one is scored once."""
    n = len(segment)
    i, ok_i = aligned(segment, pairs[:, 0], window)
    j, ok_j = aligned(segment, pairs[:, 1], window)
    ok = ok_i & ok_j
    key, where = np.unique(i[ok] * n + j[ok], return_inverse=True)
    scores = np.full(ok.shape, np.nan, np.float32)
    same = np.zeros(ok.shape, np.float32)
    if len(key):
        p_near, p_reach = scorer.over(u).near_reach(key // n, key % n)
        scores[ok], same[ok] = p_reach[where.ravel()], p_near[where.ravel()]
    return scores, same[:, window]


def verified_closures(
    scorer: HeadScore, u: np.ndarray, segment: np.ndarray, cfg: NavConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Steps 1-4 of the module docstring -> (C, 2) pairs i < j, (C,) their verified scores."""
    g = cfg.graph
    pairs = mutual_neighbours(u, segment, g.candidates, g.closure_dist, MIN_GAP)
    aligned_p, score = near_and_offset_scores(scorer, u, segment, pairs, g.window)
    keep = score >= cfg.same_p
    pairs, score = pairs[keep], score[keep]
    checked = np.nanmedian(aligned_p[keep], axis=1)
    ok = checked >= cfg.same_p
    pairs, checked = pairs[ok], np.minimum(checked[ok], score[ok])
    best = np.argsort(-checked, kind="stable")
    if g.closures_per_frame > 0:
        best = per_frame(best, pairs, g.closures_per_frame, len(u))
    best = best[: g.max_closures]
    return pairs[best], checked[best]


def closures(scorer: HeadScore, u: np.ndarray, segment: np.ndarray, cfg: NavConfig) -> np.ndarray:
    """(C, 2) the loop closures ``cfg.closures`` names over the frames u (F, D)."""
    g = cfg.graph
    if cfg.closures == "mutual":  # step 1 alone
        return mutual_neighbours(u, segment, g.candidates, g.closure_dist, MIN_GAP)
    return verified_closures(scorer, u, segment, cfg)[0]


def per_frame(order: np.ndarray, pairs: np.ndarray, limit: int, n: int) -> np.ndarray:
    """(C,) closure indices, best first -> those kept greedily while both of a closure's
    frames have fewer than ``limit`` kept closures."""
    count = np.zeros(n, np.int32)
    kept = np.zeros(len(order), bool)
    for k, c in enumerate(order):
        i, j = pairs[c]
        if count[i] < limit and count[j] < limit:
            kept[k] = True
            count[i] += 1
            count[j] += 1
    return order[kept]


CLOSURES = ("verified", "mutual")
"""nav.closures"""
