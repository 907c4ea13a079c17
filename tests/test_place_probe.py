"""The place probe's answer key (scripts/probes/place_probe.py) on hand-made poses and features."""

import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts" / "probes"))

from place_probe import pairs, relative_place, retrieval  # noqa: E402


def test_the_goal_is_placed_in_the_body_frame_of_the_view() -> None:
    # frame 0 faces +y; frame 1 is 1 m up and frame 2 1 m to the right (-x) of it
    pose = np.array([[0.0, 0.0, np.pi / 2], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    a, b, rel = pairs(pose, np.array([0, 1, 2]), 60, 3.0, np.random.default_rng(0))
    for i, j, r in zip(a, b, rel, strict=True):
        if i == 0 and j == 1:
            assert np.allclose(r, [1.0, 0.0], atol=1e-6)  # straight ahead
        if i == 0 and j == 2:
            assert np.allclose(r, [0.0, -1.0], atol=1e-6)  # to the right
    assert (a != b).all() and len(a) == 60


def test_retrieval_scores_a_place_code_and_not_a_shuffled_one() -> None:
    rng = np.random.default_rng(0)
    pose = np.c_[rng.uniform(0, 5, (400, 2)), np.zeros(400)]
    code = torch.tensor(np.c_[pose[:, :2], np.ones(400)], dtype=torch.float32)
    code = code / code.norm(dim=1, keepdim=True)
    train, query = np.arange(300), np.arange(300, 400)
    good = retrieval(code, pose, train, query)
    bad = retrieval(code[rng.permutation(400)], pose, train, query)
    assert good["within"] > 0.6 > 0.2 > bad["within"]


def test_the_mlp_learns_the_offset_from_poses_and_not_with_the_goal_hidden() -> None:
    rng = np.random.default_rng(1)
    # a wide floor: where the view is says little of where a goal under 3 m off lies
    pose = np.c_[rng.uniform(0, 20, (2000, 2)), rng.uniform(-np.pi, np.pi, 2000)]
    x = torch.tensor(
        np.c_[pose[:, :2], np.cos(pose[:, 2]), np.sin(pose[:, 2])], dtype=torch.float32
    )
    train = pairs(pose, np.arange(1600), 4000, 3.0, rng)
    val = pairs(pose, np.arange(1600, 2000), 500, 3.0, rng)
    seen = relative_place(x, train, val, 300, 0)
    blind = relative_place(x, train, val, 300, 0, blind_goal=True)
    assert seen["bearing_45"] > 0.9 and blind["bearing_45"] < 0.4  # chance: 0.25
    assert seen["median_err_m"] < 0.6 < 1.5 < blind["median_err_m"]
