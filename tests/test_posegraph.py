"""The metric map of the exploration (navigate/posegraph.py): segments as rigid chains, joined by
loop closures, from the recorded actions alone."""

from __future__ import annotations

import numpy as np

from vaimitate.learn.odometry import segment_odometry
from vaimitate.navigate.nav.posegraph import checked, solve

STEP, TURN = 0.1, 15.0


def _walk(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A random walk of n actions cut into 3 segments at runs of 3 no-ops (frames that share a
    pose across the cut): (n,) actions, (n,) segment ids."""
    action = rng.choice([0, 0, 1, 2], n)
    segment = np.zeros(n, np.int64)
    for cut in (n // 3, 2 * n // 3):
        action[cut - 3 : cut] = 3  # the no-ops before the cut: frames cut-3 .. cut share a pose
        segment[cut:] += 1
    action[-1] = -1
    return action, segment


def _align(est: np.ndarray, true: np.ndarray) -> np.ndarray:
    """est (N, 2) moved rigidly onto true (Procrustes); the residuals (N,)."""
    e, t = est - est.mean(0), true - true.mean(0)
    u, _, vt = np.linalg.svd(e.T @ t)
    r = (u @ vt).T
    return np.hypot(*((e @ r.T) - t).T)


def _closed_walk() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The walk of ``_walk(0, 300)``: (n,) segment ids, (n, 3) true and (n, 3) segment-local
    poses, and (7, 2) closures: six right ones across the two cuts, then a wrong one."""
    action, segment = _walk(np.random.default_rng(0), 300)
    one = np.zeros_like(segment)
    truth = segment_odometry(np.where(action == -1, 3, action), one, STEP, TURN)
    local = segment_odometry(action, segment, STEP, TURN)
    right = [(99, 100), (98, 100), (97, 100), (199, 200), (198, 200), (197, 200)]
    far = int(np.argmax(np.hypot(*(truth[200:, :2] - truth[10, :2]).T))) + 200
    return segment, truth, local, np.array(right + [(10, far)])


def test_the_map_recovers_the_walk_and_drops_a_wrong_closure() -> None:
    segment, truth, local, pairs = _closed_walk()
    pose, part, kept = solve(local, segment, pairs)
    assert kept.tolist() == [True] * 6 + [False]  # the wrong closure is dropped
    assert len(set(part.tolist())) == 1  # one connected map
    assert _align(pose[:, :2], truth[:, :2]).max() < 1e-6
    turn = (pose[:, 2] - truth[:, 2]) - (pose[0, 2] - truth[0, 2])
    assert np.abs((turn + np.pi) % (2 * np.pi) - np.pi).max() < 1e-6


def test_segments_no_closure_joins_are_separate_maps() -> None:
    action, segment = _walk(np.random.default_rng(1), 300)
    local = segment_odometry(action, segment, STEP, TURN)
    pose, part, _ = solve(local, segment, np.array([(99, 100)]))
    assert part[0] == part[150] != part[250]
    # inside one segment the map is the segment's own odometry, moved rigidly
    assert _align(pose[200:, :2], local[200:, :2]).max() < 1e-6
    # no closure at all (a tiny dataset): every segment is its own map
    _, alone, kept = solve(local, segment, np.zeros((0, 2), np.int64))
    assert len(set(alone.tolist())) == 3 and kept.shape == (0,)


def test_the_planner_keeps_what_the_map_kept_and_every_closure_within_a_segment() -> None:
    segment, _, local, pairs = _closed_walk()
    inside = (20, 60)  # one segment: the map cannot test it, so it is not its to drop
    pairs = np.concatenate([pairs, [inside]])
    _, _, kept = solve(local, segment, pairs)
    assert not kept[-1]  # solve keeps only closures across segments ...
    ok = checked(segment, pairs, kept)
    assert ok.tolist() == [True] * 6 + [False, True]  # ... the planner keeps this one too
