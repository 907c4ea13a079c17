"""policy_target=odometry: the homing labels (learn/homing.py) on windows whose answer is known."""

from __future__ import annotations

from pathlib import Path

import torch

from vaimitate.config import NOOP, FitConfig
from vaimitate.data.datamodule import WindowDataModule
from vaimitate.learn.homing import homing_actions
from vaimitate.learn.odometry import FORWARD, LEFT, RIGHT
from vaimitate.learn.system import VARSystem

STEP_M, TURN_DEG = 0.10, 15.0


def labels(actions: list[int]) -> list[int]:
    return homing_actions(torch.tensor([actions]), STEP_M, TURN_DEG)[0].tolist()


def test_the_last_step_is_the_recorded_action() -> None:
    # the goal is the next frame there: its move is the one that was taken
    g = torch.Generator().manual_seed(0)
    action = torch.randint(0, 4, (64, 12), generator=g)
    out = homing_actions(action, STEP_M, TURN_DEG)
    assert torch.equal(out[:, -1], action[:, -1])


def test_turn_toward_a_goal_to_the_left_then_drive_to_it() -> None:
    # 90° left, then 3 forward: the goal is 0.3 m to the start's left, facing left
    got = labels([LEFT] * 6 + [FORWARD] * 3)
    assert got == [LEFT] * 6 + [FORWARD] * 3
    # the explorer went the long way (right 270°): homing turns left, the short way
    got = labels([RIGHT] * 18 + [FORWARD] * 3)
    assert got[0] == LEFT
    assert got[18:] == [FORWARD] * 3


def test_at_the_goal_position_turn_to_its_heading_then_wait() -> None:
    # out 0.2 m, turn back, drive back, then 30° right: the goal is the start, facing 150° left
    actions = [FORWARD] * 2 + [LEFT] * 12 + [FORWARD] * 2 + [RIGHT] * 2 + [NOOP]
    got = labels(actions)
    assert got[0] == LEFT  # on the goal's position: turn the short way to its heading
    assert got[14] == FORWARD  # facing the start from 0.2 m: drive
    assert got[16] == RIGHT  # back on it, 30° left of its heading
    assert got[-1] == NOOP  # on it and facing its way: wait
    # a goal heading to the right is turned toward on the right
    assert labels([RIGHT, RIGHT, NOOP]) == [RIGHT, RIGHT, NOOP]


def test_the_policy_learns_the_homing_labels(tiny_dataset: Path) -> None:
    cfg = FitConfig(dim=8, window=6, batch_size=2, val_fraction=0.2, policy_target="odometry")
    dm = WindowDataModule(tiny_dataset, cfg)
    dm.setup()
    batch = next(iter(dm.train_dataloader()))
    system = VARSystem(cfg)
    target = system._policy_target(batch)
    assert torch.equal(target, homing_actions(batch.action, STEP_M, TURN_DEG).flatten())
    # and the recorded default is the explorer's action
    plain = VARSystem(FitConfig(dim=8, window=6))
    assert torch.equal(plain._policy_target(batch), batch.action.flatten())
    assert not torch.equal(target, batch.action.flatten())
