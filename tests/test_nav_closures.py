"""The loop closures' candidates and scores: exact k-nearest neighbours against the full
float64 matrix (navigate/nav/neighbours.py), and the head's fast paths against its plain ones
(scores.py, closures.py)."""

from __future__ import annotations

import numpy as np
import torch

from vaimitate.models.reach import PairHeads
from vaimitate.navigate.nav.closures import near_and_offset_scores
from vaimitate.navigate.nav.neighbours import coarse_dtype, mutual_neighbours, nearest
from vaimitate.navigate.nav.scores import FramePairs, HeadPairs, HeadScore, both_ways


def test_mutual_neighbours_skip_own_segment_and_need_both_ways() -> None:
    rng = np.random.default_rng(0)
    base = rng.normal(size=(4, 16)).astype(np.float32)
    feats = np.stack([base[0], base[0], base[0] + 0.01, base[1], base[2] + 0.5 * base[3]])
    feats /= np.linalg.norm(feats, axis=1, keepdims=True)
    segment = np.array([0, 0, 1, 1, 2])
    pairs = mutual_neighbours(feats, segment, k=1, max_dist=0.5, min_gap=10)
    # 0 and 1 are the same view but one step apart in one segment: never a closure. 2 is
    # nearest to both; 2's nearest is 0 or 1 (a tie), so exactly one of them pairs with it.
    assert len(pairs) == 1 and pairs[0, 1] == 2 and pairs[0, 0] in (0, 1)
    assert len(mutual_neighbours(feats, segment, k=1, max_dist=1e-4, min_gap=10)) == 0


def _full_matrix_pairs(
    feats: np.ndarray, segment: np.ndarray, k: int, max_dist: float, gap: int
) -> set[tuple[int, int]]:
    """The mutual k-nearest pairs from the whole F x F matrix (float64) with the whole mask,
    ties to the lowest column: the answer."""
    n = len(feats)
    cos = feats.astype(np.float64) @ feats.T.astype(np.float64)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    cos[(segment[i] == segment[j]) & (np.abs(i - j) < gap)] = -2.0  # the full mask
    knn = np.argsort(-cos, axis=1, kind="stable")[:, :k]
    dist = np.sqrt(np.clip(2 - 2 * np.take_along_axis(cos, knn, 1), 0, None))
    return {
        (a, int(b))
        for a in range(n)
        for b, d in zip(knn[a], dist[a], strict=True)
        if d < max_dist and a < b and a in knn[b]
    }


def test_mutual_neighbours_mask_only_the_diagonal_band_in_every_chunk() -> None:
    """The own-segment mask is applied to a band of columns per chunk (for speed): the pairs
    are those of the full-matrix mask, at chunk sizes that cut segments anywhere."""
    rng = np.random.default_rng(3)
    feats = rng.normal(size=(97, 6)).astype(np.float32)
    feats[40:60] = feats[:20] + 0.01 * rng.normal(size=(20, 6)).astype(np.float32)  # a loop
    feats /= np.linalg.norm(feats, axis=1, keepdims=True)
    segment = np.repeat(np.arange(5), [30, 25, 12, 20, 10])
    want = _full_matrix_pairs(feats, segment, 4, 1.5, 8)
    assert len(want) > 20
    for chunk in (1, 7, 16, 97, 200):
        got = mutual_neighbours(feats, segment, 4, 1.5, 8, chunk=chunk)
        assert {(int(a), int(b)) for a, b in got} == want, chunk


def _brute_nearest(x: np.ndarray, segment: np.ndarray, k: int, gap: int) -> np.ndarray:
    """(F, D) -> (F, k) each row's k nearest by float64 similarity over every column, the own
    segment's band masked, ties to the lowest column, in column order: the answer."""
    n = len(x)
    cos = x.astype(np.float64) @ x.T.astype(np.float64)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    cos[(segment[i] == segment[j]) & (np.abs(i - j) < gap)] = -2.0
    return np.sort(np.argsort(-cos, axis=1, kind="stable")[:, :k], axis=1)


def test_nearest_is_exact_whatever_precision_picks_the_candidates() -> None:
    """bfloat16 and float32 candidates give float64's k nearest with ties to the lowest
    column: few frames (every column a candidate) and many (blocks and the columns past the
    last whole one), identical twins across blocks, near ties finer than bfloat16 can see, and
    rows whose nearest crowd into one block."""
    rng = np.random.default_rng(5)
    for n, k, block, chunk in ((50, 4, 64, 16), (1000, 5, 64, 300), (777, 3, 16, 128)):
        x = rng.normal(size=(n, 12))
        t = n // 5
        x[n // 2 : n // 2 + t] = x[:t]  # identical twins, far apart in time
        x[n - 3 * t : n - 2 * t] = x[t] + 1e-4 * rng.normal(size=(t, 12))  # beyond bfloat16
        x[n - 3 :] = x[5]  # twins in the tail
        x = (x / np.linalg.norm(x, axis=1, keepdims=True)).astype(np.float32)
        segment = np.repeat(np.arange(n // 25 + 1), 25)[:n]
        want = _brute_nearest(x, segment, k, 6)
        for coarse in (torch.bfloat16, torch.float32):
            got, val = nearest(
                torch.from_numpy(x), torch.from_numpy(segment), k, 6, chunk, coarse, block
            )
            assert np.array_equal(got.numpy(), want), (n, coarse)
            assert val.dtype == torch.float64
    assert coarse_dtype() in (torch.bfloat16, torch.float32)


def test_mutual_neighbours_on_blocks_match_the_full_matrix() -> None:
    """Enough frames for the blocked top-k (F > k * 64) and a threshold under sqrt 2."""
    rng = np.random.default_rng(4)
    feats = rng.normal(size=(700, 8)).astype(np.float32)
    feats[300:420] = feats[:120] + 0.05 * rng.normal(size=(120, 8)).astype(np.float32)
    feats /= np.linalg.norm(feats, axis=1, keepdims=True)
    segment = np.repeat(np.arange(7), 100)
    want = _full_matrix_pairs(feats, segment, 5, 0.5, 10)
    assert len(want) > 50
    got = mutual_neighbours(feats, segment, 5, 0.5, 10, chunk=128)
    assert {(int(a), int(b)) for a, b in got} == want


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


def test_aligned_scores_score_each_aligned_pair_as_the_plain_loop_does() -> None:
    rng = np.random.default_rng(1)
    u = _unit(rng, 120, 8)
    segment = np.repeat(np.arange(4), 30)
    scorer = _scorer(8)
    # a run along a revisit (its aligned pairs recur) and pairs at the segments' edges
    pairs = np.array([[3, 40], [4, 41], [5, 42], [0, 59], [29, 60], [31, 119], [10, 70]])
    window = 3
    got, near = near_and_offset_scores(scorer, u, segment, pairs, window)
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
    # the pairs' own P(same place), from the same pass
    assert np.allclose(near, both_ways(scorer.near, u[pairs[:, 0]], u[pairs[:, 1]]), atol=1e-6)
    assert not np.allclose(near, got[:, window])  # near is bin 0 alone, not reach: it can fail
