"""Goal-use metrics on hand-made batches, and the named training choices of the policy
(prev_action, consistency_units, goal_horizon, horizon_power) doing what they claim."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from vaimitate.cli import app
from vaimitate.config import FitConfig
from vaimitate.data.datamodule import WindowDataModule, goal_frames, segment_spans
from vaimitate.learn import losses
from vaimitate.learn.goal_use import GoalUse, horizon_weights, switch_mask, window_horizons
from vaimitate.learn.system import VARSystem

from .test_system import random_window

runner = CliRunner()


def _logits_for(actions: torch.Tensor) -> torch.Tensor:
    """(N,) actions -> (N, 4) logits whose argmax is that action with prob ≈ 0.97."""
    return torch.nn.functional.one_hot(actions, 4).float() * 5.0


def test_switch_steps_score_zero_for_copying_and_one_for_the_truth() -> None:
    action = torch.tensor([0, 0, 1, 1, 2, 0, 3])
    prev = torch.tensor([-1, 0, 0, 1, 1, 2, 0])  # switches at 2, 4, 5, 6 (index 0 has no prev)
    assert switch_mask(action, prev).tolist() == [False, False, True, False, True, True, True]
    horizon = torch.arange(7, 0, -1)
    copy, truth = GoalUse(7), GoalUse(7)
    copy.update(_logits_for(prev.clamp(min=0)), action, prev, horizon)
    truth.update(_logits_for(action), action, prev, horizon)
    c, t = copy.compute(), truth.compute()
    assert c["switch_steps"] == t["switch_steps"] == 4
    assert c["policy_acc_switch"] == 0.0 and t["policy_acc_switch"] == 1.0
    # NLL of a wrong 5-logit guess: -log(e^0 / (e^5 + 3)) vs the right one's
    assert c["policy_nll_switch"] == pytest.approx(np.log(np.e**5 + 3), abs=1e-4)
    assert t["policy_nll_switch"] == pytest.approx(np.log(1 + 3 * np.e**-5), abs=1e-4)
    # copying is right exactly at the repeats (indices 1, 3: horizons 6, 4) and at index 0
    # (horizon 7), where "none" clamps to action 0; wrong at every switch
    acc = c["policy_acc_by_horizon"]
    assert acc == [0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0]


def test_by_horizon_counts_the_steps_to_the_goal() -> None:
    h = window_horizons(2, 3, torch.device("cpu"))
    assert h.tolist() == [[3, 2, 1], [3, 2, 1]]
    gu = GoalUse(4)  # horizon 4 never occurs: None, not 0
    action = torch.tensor([1, 2, 3, 1, 2, 3])
    logits = _logits_for(torch.tensor([1, 2, 0, 1, 0, 0]))  # right at h=3 twice, h=2 once
    gu.update(logits, action, torch.full((6,), -1), h.flatten())
    assert gu.compute()["policy_acc_by_horizon"] == [0.0, 0.5, 1.0, None]


def test_prev_action_none_and_dropout_change_the_policy_input() -> None:
    batch = random_window(4, 12)
    keep = VARSystem(FitConfig(dim=8))
    none = VARSystem(FitConfig(dim=8, prev_action="none"))
    drop = VARSystem(FitConfig(dim=8, prev_action="dropout", prev_dropout=0.5))
    assert torch.equal(keep._prev_input(batch.prev_action), batch.prev_action)
    assert (none._prev_input(batch.prev_action) == -1).all()
    drop.train()
    dropped = drop._prev_input(batch.prev_action)
    known = batch.prev_action >= 0
    share = float((dropped[known] == -1).float().mean())
    assert 0.3 < share < 0.7  # about prev_dropout of the known ones
    kept = dropped >= 0
    assert torch.equal(dropped[kept], batch.prev_action[kept])
    drop.eval()  # validation and trials see the previous action
    assert torch.equal(drop._prev_input(batch.prev_action), batch.prev_action)
    # a policy trained without it is not handed one at test either
    phi = torch.randn(2, 8)
    a = none.policy_step(phi, phi, torch.tensor([0, 1]))[0]
    b = none.policy_step(phi, phi, torch.tensor([-1, -1]))[0]
    assert torch.equal(a, b)
    # and the losses differ where the input did
    assert not torch.equal(keep.compute_losses(batch).loss, none.compute_losses(batch).loss)


def test_the_mlp_policy_is_memoryless_and_trains() -> None:
    system = VARSystem(FitConfig(dim=8, policy_net="mlp", prev_action="none"))
    phi, goal = torch.randn(2, 5, 8), torch.randn(2, 8)
    prev = torch.full((2, 5), -1)
    logits, state = system.policy(phi, goal, prev)
    assert state is None and logits.shape == (2, 5, 4)
    changed = phi.clone()
    changed[:, :2] += 1.0  # earlier views differ: a memoryless policy's later logits do not
    assert torch.equal(system.policy(changed, goal, prev)[0][:, 2:], logits[:, 2:])
    out = system.compute_losses(random_window(2, 6))
    out.loss.backward()
    assert all(p.grad is not None for p in system.policy.parameters())


def test_next_goal_weight_adds_the_policy_on_next_frame_goals() -> None:
    """The term is the policy's cross-entropy with each step's next frame as its goal, weighted
    into the loss; off, there is no such term and the loss is today's."""
    batch = random_window(3, 7)
    off = VARSystem(FitConfig(dim=8))
    on = VARSystem(FitConfig(dim=8, next_goal_weight=2.0))
    on.load_state_dict(off.state_dict())  # the same weights: only the term differs
    a, b = off.compute_losses(batch), on.compute_losses(batch)
    assert "next_goal" not in a.terms
    with torch.no_grad():
        phi = b.phi  # (B, T + 1, D)
        logits, _ = on.policy(phi[:, :-1], phi[:, 1:], batch.prev_action)
        want = torch.nn.functional.cross_entropy(logits.flatten(0, 1), batch.action.flatten())
    assert torch.allclose(b.terms["next_goal"], want)
    assert torch.allclose(b.loss, a.loss + 2.0 * want)
    # the window's last-frame goal would give another value: the term reads the next frames
    with torch.no_grad():
        last, _ = on.policy(phi[:, :-1], phi[:, -1], batch.prev_action)
    other = torch.nn.functional.cross_entropy(last.flatten(0, 1), batch.action.flatten())
    assert not torch.allclose(other, want)


def test_horizon_weights_favour_the_last_steps_and_keep_mean_one() -> None:
    w = horizon_weights(2, 4, 1.0, torch.device("cpu"))  # h = 4, 3, 2, 1
    want = torch.tensor([1 / 4, 1 / 3, 1 / 2, 1.0])
    assert torch.allclose(w, (want / want.mean()).expand(2, -1))
    assert torch.allclose(w.mean(), torch.tensor(1.0))
    assert torch.equal(horizon_weights(2, 4, 0.0, torch.device("cpu")), torch.ones(2, 4))
    assert w[0, -1] / w[0, 0] == pytest.approx(4.0)  # power 1: h = 1 weighs 4 times h = 4
    sq = horizon_weights(1, 4, 2.0, torch.device("cpu"))
    assert sq[0, -1] / sq[0, 0] == pytest.approx(16.0)


def test_horizon_power_weights_the_action_term_by_steps_to_the_goal() -> None:
    """The action term is the horizon-weighted mean of the per-step cross-entropies; off, the
    plain mean; every other term is untouched."""
    batch = random_window(3, 5)
    off = VARSystem(FitConfig(dim=8))
    on = VARSystem(FitConfig(dim=8, horizon_power=1.0))
    on.load_state_dict(off.state_dict())
    a, b = off.compute_losses(batch), on.compute_losses(batch)
    with torch.no_grad():
        ce = torch.nn.functional.cross_entropy(
            b.policy_logits, batch.action.flatten(), reduction="none"
        ).view(3, 5)
    w = 1.0 / torch.arange(5, 0, -1).float()
    w = w / w.mean()
    assert torch.allclose(b.terms["action"], (ce * w).mean())
    assert torch.allclose(a.terms["action"], ce.mean())
    assert not torch.allclose(a.terms["action"], b.terms["action"])
    for name in ("forward", "inverse", "consistency"):
        assert torch.allclose(a.terms[name], b.terms[name])


def test_consistency_in_the_papers_units_is_d_times_the_mean() -> None:
    g = torch.Generator().manual_seed(0)
    pred, target = torch.randn(5, 32, generator=g), torch.randn(5, 32, generator=g)
    mean = losses.consistency(pred, target, "mean")
    summed = losses.consistency(pred, target, "sum")
    assert summed == pytest.approx(32 * mean)
    assert summed == pytest.approx(float((pred - target).pow(2).sum(-1).mean()))


def test_goal_frames_reach_k_and_stay_in_the_segment() -> None:
    spans = np.array([[0, 100], [101, 30]])  # segment 0: frames 0..100; segment 1: 101..131
    starts = np.array([0, 10, 50, 101, 105])
    rng = np.random.default_rng(0)
    many = np.stack([goal_frames(starts, spans, 20, 45, rng) for _ in range(400)])
    h = many - starts
    assert h.min() >= 20
    assert h[:, :3].max() == 45  # long enough: horizons reach K
    assert (many[:, 3:] <= 131).all() and h[:, 3].max() == 30  # cut at the segment's end
    same = goal_frames(starts, spans, 20, 0, rng)
    assert np.array_equal(same, starts + 20)  # K = 0: the window's last frame


def test_datamodule_goals_come_from_further_along_the_segment(tiny_dataset: Path) -> None:
    cfg = FitConfig(window=4, batch_size=2, goal_horizon=8, val_fraction=0.2)
    dm = WindowDataModule(tiny_dataset, cfg)
    dm.setup()
    batch = next(iter(dm.train_dataloader()))
    starts = dm.train_dataloader().dataset.starts
    goals = dm.train_dataloader().dataset.goals
    assert goals is not None and (goals - starts >= 4).all() and (goals - starts <= 8).all()
    assert (goals - starts > 4).any()  # some goals lie past the window
    segs = dm.cat.segment
    assert (segs[goals] == segs[starts]).all()
    assert batch.goal.shape == (2, 1, 42, 42)
    # validation keeps the paper's goal: the window's last frame
    vb = next(iter(dm.val_dataloader()))
    assert torch.equal(vb.goal, vb.obs[:, -1])
    assert segment_spans(dm.cat).shape[1] == 2


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("prev_action=sometimes", "unknown prev_action 'sometimes' (valid: dropout, keep, none)"),
        ("prev_dropout=1.5", "prev_dropout must be in [0, 1]"),
        ("next_goal_weight=-1", "next_goal_weight must be >= 0 and finite, got -1"),
        ("next_goal_weight=nan", "next_goal_weight must be >= 0 and finite, got nan"),
        ("horizon_power=-1", "horizon_power must be >= 0 and finite, got -1"),
        ("horizon_power=inf", "horizon_power must be >= 0 and finite, got inf"),
        ("horizon_power=1,goal_horizon=40", "horizon_power needs goal_horizon=0"),
        ("policy_net=gru", "unknown policy_net 'gru' (valid: lstm, mlp)"),
        ("consistency_units=bits", "unknown consistency_units 'bits' (valid: mean, sum)"),
        ("goal_horizon=5", "goal_horizon must be 0 (the window's last frame) or at least window"),
        ("policy_state=sometimes", "unknown policy_state 'sometimes' (valid: carry, reset)"),
        ("policy_net=mlp,policy_state=carry", "policy_state=carry needs policy_net=lstm"),
        ("policy_target=expert", "unknown policy_target 'expert' (valid: odometry, recorded)"),
        ("policy_target=odometry,goal_horizon=40", "policy_target=odometry needs goal_horizon=0"),
    ],
)
def test_bad_policy_settings_are_one_line_errors(
    tiny_dataset: Path, tmp_path: Path, override: str, message: str
) -> None:
    res = runner.invoke(
        app,
        ["fit", "--data", str(tiny_dataset), "--config", "tiny", "--runs", str(tmp_path)]
        + [a for o in override.split(",") for a in ("--set", o)],
    )
    assert res.exit_code == 2, res.output
    assert message in res.output and "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1
