"""policy_state=carry: lanes of consecutive windows, and the LSTM state carried along them."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch

from vaimitate.config import FitConfig
from vaimitate.data.datamodule import WindowDataModule
from vaimitate.data.lanes import lanes
from vaimitate.learn.system import VARSystem
from vaimitate.models.policy import carried_state

from .test_system import random_window


def test_lanes_chain_segments_and_mark_where_a_window_continues() -> None:
    T = 10
    # three segments' windows: 3 at 0.., 2 at 100.., 4 at 200..
    starts = np.array([0, 10, 20, 100, 110, 200, 210, 220, 230])
    for seed in range(5):
        index, cont = lanes(starts, T, 2, np.random.default_rng(seed))
        assert index.shape == cont.shape == (4, 2)  # 9 // 2 rows: one window left out
        assert len(np.unique(index)) == index.size  # no window twice
        s = starts[index]  # (L, 2)
        # a window continues the row above exactly when it is the next window of its segment
        np.testing.assert_array_equal(cont[1:], s[1:] == s[:-1] + T)
        assert not cont[0].any()
        # each lane holds its segments' windows in order
        for b in range(2):
            col = s[:, b]
            same = col[1:] // 100 == col[:-1] // 100
            assert (col[1:][same] == col[:-1][same] + T).all()
        assert cont.sum() >= 9 - 3 - 2 - 2  # only run starts and lane cuts reset


def test_lanes_of_no_window_are_empty() -> None:
    index, cont = lanes(np.array([0, 5]), 5, 3, np.random.default_rng(0))  # 2 windows, 3 lanes
    assert index.shape == (0, 3) and cont.shape == (0, 3)


def test_carry_batches_continue_their_lane_in_the_real_shards(tiny_dataset: Path) -> None:
    cfg = FitConfig(window=4, batch_size=2, val_fraction=0.2, dim=16, policy_state="carry")
    dm = WindowDataModule(tiny_dataset, cfg)
    dm.setup("fit")
    batches = list(dm.train_dataloader())
    assert len(batches) >= 3
    continued = 0
    for prev, cur in zip(batches[:-1], batches[1:], strict=True):
        assert cur.cont is not None and cur.cont.shape == (2,)
        for b in range(2):
            if cur.cont[b]:
                continued += 1
                # the next window starts on the frame the last one ended on
                assert torch.equal(cur.obs[b, 0], prev.obs[b, -1])
                assert torch.equal(cur.pose[b, 0], prev.pose[b, -1])
                assert int(cur.prev_action[b, 0]) == int(prev.action[b, -1])
    assert continued > 0
    assert not batches[0].cont.any()
    # reset: every window alone
    plain = WindowDataModule(tiny_dataset, dataclasses.replace(cfg, policy_state="reset"))
    plain.setup("fit")
    assert not any(bool(b.cont.any()) for b in plain.train_dataloader())


def test_carry_feeds_the_last_state_and_zeroes_a_new_segment() -> None:
    torch.manual_seed(0)
    system = VARSystem(FitConfig(dim=8, policy_state="carry")).train()
    batch = random_window(b=3, t=4)
    first = system.compute_losses(batch)
    assert first.policy_state is not None and first.policy_state[0].shape == (1, 3, 8)
    system._carry = tuple(x.detach() for x in first.policy_state)
    nxt = batch._replace(cont=torch.tensor([True, False, True]))
    h, c = carried_state(system._carry, nxt.cont)
    assert torch.equal(h[:, 1], torch.zeros_like(h[:, 1]))  # a segment's first window: zeros
    assert torch.equal(h[:, 0], first.policy_state[0][:, 0])
    carried = system.compute_losses(nxt, (h, c)).policy_logits.view(3, 4, 4)
    fresh = system.compute_losses(nxt).policy_logits.view(3, 4, 4)
    assert not torch.allclose(carried[0], fresh[0])  # the carried lane sees its past
    assert torch.allclose(carried[1], fresh[1])  # the reset lane does not
    assert carried_state(system._carry, torch.zeros(3, dtype=torch.bool)) is None


def test_carry_needs_the_lstm() -> None:
    with pytest.raises(ValueError, match="policy_state=carry needs policy_net=lstm"):
        VARSystem(FitConfig(dim=8, policy_state="carry", policy_net="mlp"))
