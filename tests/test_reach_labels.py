"""The reach stage's labels: gap bins of pairs of one segment, and the local controller's first
recorded move (learn/reach.py)."""

from __future__ import annotations

import numpy as np
import torch

from vaimitate.config import ReachConfig
from vaimitate.learn.reach import FAR, Frames, controller_pairs, reach_pairs
from vaimitate.models.reach import gap_bins

SPANS = np.array([[0, 9], [10, 19]])  # two segments: frames 0-9 and 10-29


def test_reach_pairs_are_labelled_by_their_segments() -> None:
    cfg = ReachConfig(near=1, reach=2, max_gap=3, far_gap=12, far_weight=0.25)
    frames = Frames(SPANS, 30)
    pairs, bins, weight = reach_pairs(frames, 3000, cfg, np.random.default_rng(0))
    seg = frames.seg
    one = seg[pairs[:, 0]] == seg[pairs[:, 1]]
    d = pairs[:, 1] - pairs[:, 0]
    pos = one & (d >= 0) & (d <= 3)
    assert pos.any() and (bins[~pos] == 3).all() and (~pos).any()
    # positives: one segment, i before j, 0..max_gap apart, binned by gap, weight 1
    assert d[pos].min() >= 0 and (bins[pos] == np.array([0, 0, 1, 2])[d[pos]]).all()
    assert (weight[pos] == 1).all()
    # same-segment negatives only where a segment is long enough, at the lower weight
    same = one & ~pos
    assert same.any() and (d[same] >= 12).all()
    assert (weight[same] == 0.25).all() and (weight[~one] == 1).all()
    gaps = gap_bins(torch.tensor([0, 1, 2, 3, 4, FAR]), near=1, reach=2, max_gap=3)
    assert gaps.tolist() == [0, 0, 1, 2, 3, 3]


def test_controller_labels_are_the_first_recorded_move() -> None:
    cfg = ReachConfig(controller_gap=3)
    action = np.array([3, 3, 1, 0, 2, 3, 0, 0, 1, -1] + [0] * 19 + [-1])
    pairs, label = controller_pairs(Frames(SPANS, 30), action, 2000, cfg, np.random.default_rng(1))
    assert len(pairs) > 100
    for (i, j), a in zip(pairs, label, strict=True):
        moves = [int(x) for x in action[i:j] if x not in (3, -1)]
        assert 1 <= j - i <= 3 and a == moves[0]
    # a pair with only no-ops between it has no label and is left out
    assert not ((pairs[:, 0] == 0) & (pairs[:, 1] == 2)).any()
