"""The graph build's fast paths give the plain paths' answers: the reach head on pairs by index
(both orders at once, the first layer split per frame) and the aligned-offset scores scored once
per distinct pair."""

from __future__ import annotations

import numpy as np
import torch

from vaimitate.models.reach import PairHeads
from vaimitate.navigate.graph import near_and_offset_scores, offset_scores
from vaimitate.navigate.scores import FramePairs, HeadPairs, HeadScore, both_ways


def _unit(rng: np.random.Generator, n: int, d: int) -> np.ndarray:
    u = rng.normal(size=(n, d)).astype(np.float32)
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def _scorer(d: int) -> HeadScore:
    torch.manual_seed(0)
    heads = PairHeads(d, hidden=32).eval()
    return HeadScore(None, heads)  # the scores read only the heads


def test_the_head_on_pairs_by_index_matches_two_calls_on_their_features() -> None:
    rng = np.random.default_rng(0)
    u = _unit(rng, 50, 8)
    scorer = _scorer(8)
    i, j = rng.integers(0, 50, 300), rng.integers(0, 50, 300)
    fast, plain = HeadPairs(scorer.heads, u), FramePairs(scorer, u)
    for kind in ("near", "reach"):
        want = both_ways(getattr(scorer, kind), u[i], u[j])
        assert np.allclose(getattr(plain, kind)(i, j), want, atol=1e-7)
        assert np.allclose(getattr(fast, kind)(i, j), want, atol=1e-6), kind
        assert not np.allclose(want, want[::-1])  # the pairs differ: the check can fail
    HeadPairs.BATCH = 7  # batches cut anywhere give the same scores
    try:
        assert np.allclose(fast.reach(i, j), both_ways(scorer.reach, u[i], u[j]), atol=1e-6)
    finally:
        HeadPairs.BATCH = 65536
    assert fast.near(i[:0], j[:0]).shape == (0,)
    for pairs in (fast, plain):  # one pass for both gives each as its own call does
        near, reach = pairs.near_reach(i, j)
        assert np.allclose(near, pairs.near(i, j), atol=1e-7)
        assert np.allclose(reach, pairs.reach(i, j), atol=1e-7)
    assert fast.near_reach(i[:0], j[:0])[0].shape == (0,)


def test_offset_scores_score_each_aligned_pair_as_the_plain_loop_does() -> None:
    rng = np.random.default_rng(1)
    u = _unit(rng, 120, 8)
    segment = np.repeat(np.arange(4), 30)
    scorer = _scorer(8)
    # a run along a revisit (its aligned pairs recur) and pairs at the segments' edges
    pairs = np.array([[3, 40], [4, 41], [5, 42], [0, 59], [29, 60], [31, 119], [10, 70]])
    window = 3
    got = offset_scores(scorer, u, segment, pairs, window)
    want = np.full(got.shape, np.nan, np.float32)
    for c, (a, b) in enumerate(pairs):
        for k, o in enumerate(range(-window, window + 1)):
            i, j = a + o, b + o
            inside = 0 <= i < 120 and 0 <= j < 120
            if inside and segment[i] == segment[a] and segment[j] == segment[b]:
                want[c, k] = both_ways(scorer.reach, u[[i]], u[[j]])[0]
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert np.isnan(want).sum() > 5 and (~np.isnan(want[:, window])).all()  # edges, o = 0
    assert np.allclose(got[~np.isnan(got)], want[~np.isnan(want)], atol=1e-6)
    # with near: the same reach scores, and the pairs' own P(same place) from the same pass
    again, near = near_and_offset_scores(scorer, u, segment, pairs, window)
    assert np.array_equal(again, got, equal_nan=True)
    assert np.allclose(near, both_ways(scorer.near, u[pairs[:, 0]], u[pairs[:, 1]]), atol=1e-6)
    assert not np.allclose(near, got[:, window])  # near is bin 0 alone, not reach: it can fail
