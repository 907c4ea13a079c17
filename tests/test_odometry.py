"""Odometry from the recorded actions (learn/odometry.py) and the stop pairs built on it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from vaimitate.data.frames import load_catalog
from vaimitate.learn.odometry import (
    catalog_odometry,
    relative,
    segment_odometry,
    window_odometry,
)
from vaimitate.learn.reach import Frames
from vaimitate.learn.threshold import across_pairs, odometry_pairs, pose_pairs

F, R, L, N = 0, 1, 2, 3


def test_odometry_integrates_a_known_path() -> None:
    # segment 0: forward, left 90° (6 turns), forward twice; segment 1 starts again at zero
    action = np.array([F] + [L] * 6 + [F, F, -1] + [N, R, -1])
    segment = np.array([0] * 10 + [1] * 3)
    odo = segment_odometry(action, segment, 0.1, 15.0)
    assert np.allclose(odo[1], [0.1, 0, 0]) and np.allclose(odo[7], [0.1, 0, np.pi / 2])
    assert np.allclose(odo[9], [0.1, 0.2, np.pi / 2])  # left of the start after the turn
    assert np.allclose(odo[10:], [[0, 0, 0], [0, 0, 0], [0, 0, -np.pi / 12]])
    m, deg = relative(odo, np.array([[0, 9], [1, 7], [10, 12]]))
    assert np.allclose(m, [np.hypot(0.1, 0.2), 0, 0]) and np.allclose(deg, [90, 90, 15])


def test_odometry_agrees_with_the_recorded_poses(tiny_dataset: Path) -> None:
    """The positive control: in the kinematic room every action moves by its nominal step, so
    integrated actions give the recorded relative poses (which no label ever reads)."""
    cat = load_catalog(tiny_dataset)
    odo = catalog_odometry(cat)
    starts = np.flatnonzero(np.r_[True, cat.segment[1:] != cat.segment[:-1]])
    ends = np.r_[starts[1:], len(cat.segment)] - 1
    frames = Frames(np.stack([starts, ends - starts], 1), len(cat.segment))
    pairs = frames.ahead(2000, 0, 40, np.random.default_rng(0))
    assert len(pairs) > 500
    m, deg = relative(odo, pairs)
    pose = cat.pose.astype(np.float64)
    true_m, true_deg = relative(np.c_[pose[:, :2], pose[:, 2]], pairs)
    assert np.abs(m - true_m).max() < 1e-4 and np.abs(deg - true_deg).max() < 1e-3
    assert m.max() > 0.3  # the pairs are not all at one place


def test_window_odometry_is_segment_odometry_per_window() -> None:
    action = torch.tensor([[F, L, L, F, N], [R] * 5])
    odo = window_odometry(action, 0.1, 15.0)
    assert odo.shape == (2, 6, 3)
    for w in range(2):
        seg = segment_odometry(np.r_[action[w].numpy(), -1], np.zeros(6, np.int64), 0.1, 15.0)
        assert np.allclose(odo[w].numpy(), seg, atol=1e-6)


def test_odometry_stop_pairs_label_one_window_by_its_actions() -> None:
    # one window: forward 6 times (0.6 m), then turn back: frames 1-5 are within 0.5 m of
    # frame 0, the bound included as the success region includes it (learn/threshold.within)
    action = torch.tensor([[F] * 6 + [L] * 4])
    odo = window_odometry(action, 0.1, 15.0)  # (1, 11, 3)
    phi = torch.randn(1, 11, 8)
    near, far = odometry_pairs(phi, odo, near_m=0.5, near_deg=45.0)
    assert near.numel() + far.numel() == 11 * 10 // 2  # every pair once, none with itself
    m, deg = relative(odo[0].double().numpy(), np.array([[0, 5], [0, 6], [6, 9], [6, 10]]))
    assert m[0] == pytest.approx(0.5) and m[1] == pytest.approx(0.6)
    assert deg[2] == pytest.approx(45) and deg[3] == pytest.approx(60)
    d = torch.cdist(
        torch.nn.functional.normalize(phi[0], dim=-1)[None],
        torch.nn.functional.normalize(phi[0], dim=-1)[None],
    )[0]
    assert torch.isclose(near, d[0, 5]).any() and torch.isclose(far, d[0, 6]).any()
    assert torch.isclose(near, d[6, 9]).any() and torch.isclose(far, d[6, 10]).any()


def test_pose_and_odometry_labels_agree_on_the_bounds_whatever_the_rounding() -> None:
    """Pairs exactly 0.5 m or 45 degrees apart: float32 poses and float64 odometry round them to
    either side of the bound; both labellings must call them near (7 % of a window's pairs
    disagreed before, scripts/probes/stop_labels.py)."""
    from vaimitate.learn.threshold import within

    m = torch.tensor([0.5, 0.5 + 2e-7, 0.5 - 2e-7, 0.6], dtype=torch.float64)
    deg = torch.tensor([45.0, 45.0 + 2e-5, 0.0, 0.0], dtype=torch.float64)
    assert within(m, deg, 0.5, 45.0).tolist() == [True, True, True, False]


def test_across_stop_pairs_skip_one_windows_pairs_and_identical_views() -> None:
    pose = torch.zeros(2, 3, 3)  # every frame at one pose: all near by pose
    phi = torch.randn(2, 3, 4, generator=torch.Generator().manual_seed(0))
    phi[1, 0] = phi[0, 0]  # an identical view in the other window: left out
    near, far = across_pairs(phi, pose)
    assert far.numel() == 0 and near.numel() == 3 * 3 - 1
    near_all, _ = pose_pairs(phi, pose)
    assert near_all.numel() == 6 * 5 // 2
