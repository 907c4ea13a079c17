"""The LightningModule: one batch overfits, same seed ⇒ same losses, the stop threshold, a real
Trainer run for every variant, and a checkpoint that rebuilds the system alone."""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Iterator
from pathlib import Path

import lightning as L
import pytest
import torch
from torch.utils.data import DataLoader, Dataset

from vaimitate.config import FitConfig, to_dict
from vaimitate.data.batch import Window
from vaimitate.learn.system import FORWARD_LOSSES, MODELS, VARSystem
from vaimitate.learn.threshold import (
    far_rate_threshold,
    pose_pairs,
    step_pairs,
    unit_distance,
    youden_threshold,
)

D = 16


def random_window(b: int, t: int, seed: int = 0) -> Window:
    """B windows of T random transitions with random greyscale frames."""
    g = torch.Generator().manual_seed(seed)
    obs = torch.randint(0, 256, (b, t + 1, 1, 42, 42), generator=g, dtype=torch.uint8)
    action = torch.randint(0, 4, (b, t), generator=g)
    prev = torch.cat([torch.full((b, 1), -1), action[:, :-1]], dim=1)
    pose = torch.rand(b, t + 1, 3, generator=g)
    return Window(obs, action, prev, obs[:, -1], pose)


class Windows(Dataset):
    """A few in-memory windows; the default collate stacks them into a batched ``Window``."""

    def __init__(self, n: int, t: int, seed: int = 0) -> None:
        self.batch = random_window(n, t, seed)

    def __len__(self) -> int:
        return self.batch.obs.shape[0]

    def __getitem__(self, i: int) -> Window:
        return Window(*(x[i] for x in self.batch[:5]), cont=torch.tensor(False))


@pytest.mark.parametrize(
    ("model", "fusion", "loss"),
    [
        ("ours", "concat", "ntuple"),
        ("ours", "gated", "triplet"),
        ("zsi", "concat", "regression"),
        ("inverse", "concat", "regression"),
    ],
)
def test_one_batch_overfits(model: str, fusion: str, loss: str) -> None:
    torch.set_num_threads(1)  # small tensors: one thread is as fast and leaves the other core
    cfg = FitConfig(model=model, fusion=fusion, loss=loss, dim=32, lr=1e-3)
    system = VARSystem(cfg)
    optimiser = system.configure_optimizers()
    batch = random_window(4, 6)
    history = []
    for _ in range(100):
        out = system.compute_losses(batch)
        optimiser.zero_grad()
        out.loss.backward()
        optimiser.step()
        history.append(out.loss.item())
    assert history[-1] < 0.5 * history[0], history[::10]
    assert out.terms["inverse"].item() < 0.5  # random frames: it has to memorise the batch


def first_losses(cfg: FitConfig, steps: int = 3) -> list[float]:
    system = VARSystem(cfg)
    optimiser = system.configure_optimizers()
    batch = random_window(2, 4)
    found = []
    for _ in range(steps):
        loss = system.compute_losses(batch).loss
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        found.append(loss.item())
    return found


def test_same_seed_gives_the_same_losses() -> None:
    cfg = FitConfig(model="ours", loss="triplet", dim=D, lr=1e-3, seed=3)
    torch.manual_seed(0)
    first = first_losses(cfg)
    torch.manual_seed(123)  # the global RNG must not matter
    assert first_losses(cfg) == first
    assert first_losses(FitConfig(model="ours", loss="triplet", dim=D, lr=1e-3, seed=4)) != first


def test_unknown_keys_list_the_valid_ones() -> None:
    with pytest.raises(ValueError, match="inverse, ours, zsi"):
        VARSystem(FitConfig(model="icm"))
    with pytest.raises(ValueError, match="ntuple, regression, triplet"):
        VARSystem(FitConfig(loss="contrastive"))
    with pytest.raises(ValueError, match="concat, gated"):
        VARSystem(FitConfig(fusion="film"))
    with pytest.raises(ValueError, match="far-rate, youden"):
        VARSystem(FitConfig(stop_rule="median"))
    with pytest.raises(ValueError, match="odometry, pose, pose-across, steps"):
        VARSystem(FitConfig(stop_pairs="gap"))


def test_youden_threshold_separates_hand_made_distances() -> None:
    near = torch.tensor([0.05, 0.10, 0.20, 0.30, 0.55])
    far = torch.tensor([0.40, 0.50, 0.60, 0.70, 0.80, 0.90])
    found = youden_threshold(near, far)
    assert found is not None
    # cutting after 0.30 keeps 4/5 near and 0/6 far (J = 0.8); after 0.55: 5/5 and 2/6 (0.67)
    assert found.threshold == pytest.approx(0.35)
    assert found.near_under == pytest.approx(0.8)
    assert found.far_under == pytest.approx(0.0)
    assert youden_threshold(near, torch.zeros(0)) is None


def test_youden_threshold_keeps_ties_on_one_side() -> None:
    found = youden_threshold(torch.tensor([0.1, 0.5]), torch.tensor([0.5, 0.5, 0.9]))
    assert found is not None
    # a cut at 0.5 would take one near and two far pairs; below it: J = 0.5 - 0 is best
    assert found.threshold == pytest.approx(0.3)


def test_far_rate_threshold_keeps_far_pairs_under_budget() -> None:
    near = torch.tensor([0.05, 0.10, 0.20, 0.30, 0.55])
    far = torch.tensor([0.15, 0.40, 0.50, 0.60, 0.70, 0.80, 0.90, 1.0, 1.1, 1.2])
    # budget 10 %: one far pair (0.15) may fall under; the largest such cut is after 0.30
    found = far_rate_threshold(near, far, 0.1)
    assert found is not None
    assert found.threshold == pytest.approx(0.35)
    assert (found.near_under, found.far_under) == (pytest.approx(0.8), pytest.approx(0.1))
    # budget 0: under the first far pair, after 0.10
    zero = far_rate_threshold(near, far, 0.0)
    assert zero is not None and zero.threshold == pytest.approx(0.125)
    assert zero.near_under == pytest.approx(0.4) and zero.far_under == 0.0
    # a far pair closest of all: the threshold sits under every distance
    never = far_rate_threshold(torch.tensor([0.5]), torch.tensor([0.1, 0.9]), 0.0)
    assert never is not None and never.threshold < 0.1 and never.near_under == 0.0
    assert far_rate_threshold(near, torch.zeros(0)) is None


def test_step_pairs_use_near_and_far_gaps() -> None:
    t1 = 14
    angle = torch.arange(t1, dtype=torch.float32) * 0.1  # features on a circle, 0.1 rad a step
    phi = torch.stack([angle.cos(), angle.sin()], dim=-1)[None].repeat(2, 1, 1) * 5.0
    near, far = step_pairs(phi, torch.zeros(2, t1, 3))
    assert near.shape == (2 * (t1 - 1),)  # gap 1 only
    assert far.shape == (2 * sum(t1 - k for k in range(11, t1)),)  # gaps 11..13
    assert torch.allclose(near, torch.full_like(near, 2 * math.sin(0.05)), atol=1e-5)
    assert far.min() > 2 * math.sin(0.5)
    assert torch.allclose(unit_distance(phi[0, :1], phi[0, 1:2]), near[:1], atol=1e-5)


def test_pose_pairs_label_by_the_success_region_across_windows() -> None:
    # Two windows of two frames. Window 0: (0, 0, 0°) and (3, 0, 0°); window 1: (0.3, 0, 170°)
    # and (0.2, 0.2, 30°): the pairs 0-3 (0.28 m, 30°) and, across the yaw wrap, none else.
    pose = torch.tensor([[[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]], [[0.3, 0.0, 170.0], [0.2, 0.2, 30.0]]])
    pose[..., 2] = torch.deg2rad(pose[..., 2])
    phi = torch.eye(4).view(2, 2, 4).clone()
    phi[1, 1] = phi[0, 0] * 3 + phi[0, 1] * 0.1  # frame 3 looks like frame 0
    near, far = pose_pairs(phi, pose, near_m=0.5, near_deg=45.0)
    assert near.shape == (1,) and far.shape == (5,)  # 6 pairs of 4 frames
    assert near[0] == pytest.approx(unit_distance(phi[0, 0], phi[1, 1]).item(), abs=1e-5)
    assert near[0] < far.min()
    # headings wrap: 350° and 10° are 20° apart
    wrap = torch.deg2rad(torch.tensor([[[0.0, 0.0, 350.0], [0.1, 0.0, 10.0]]]))
    wrap[..., :2] = torch.tensor([[0.0, 0.0], [0.1, 0.0]])
    near, far = pose_pairs(torch.randn(1, 2, 4), wrap)
    assert (near.numel(), far.numel()) == (1, 0)


def trainer(tmp_path: Path, **kwargs: object) -> L.Trainer:
    settings: dict[str, object] = {
        "default_root_dir": tmp_path,
        "accelerator": "cpu",
        "devices": 1,
        "logger": False,
        "enable_checkpointing": False,
        "enable_progress_bar": False,
        "enable_model_summary": False,
        "gradient_clip_val": 40.0,
    }
    return L.Trainer(**(settings | kwargs))


VARIANTS = list(itertools.product(sorted(MODELS), ["concat", "gated"], sorted(FORWARD_LOSSES)))


@pytest.mark.parametrize(("model", "fusion", "loss"), VARIANTS)
def test_fast_dev_run_for_every_variant(tmp_path: Path, model: str, fusion: str, loss: str) -> None:
    torch.set_num_threads(1)
    system = VARSystem(FitConfig(model=model, fusion=fusion, loss=loss, dim=8))
    loader = DataLoader(Windows(2, 12), batch_size=2)  # 13 frames: gaps up to 12 give far pairs
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", ".*does not have many workers.*")
        trainer(tmp_path, fast_dev_run=1).fit(system, loader, loader)
    logged = system.trainer.callback_metrics
    assert math.isfinite(float(logged["train/loss"]))
    assert {"val/loss", "val/inverse", "val/inverse_acc", "val/threshold"} <= set(logged)
    if model != "inverse":
        assert {"train/forward", "train/consistency", "val/forward_top1"} <= set(logged)
    assert torch.isfinite(system.stop_threshold)


def test_checkpoint_alone_rebuilds_the_system(tmp_path: Path) -> None:
    torch.set_num_threads(1)
    cfg = FitConfig(model="ours", fusion="gated", loss="ntuple", dim=D)
    env = {"room": "default", "forward_step_m": 0.1}
    system = VARSystem(cfg, env=env, data_fingerprint="abc123")
    loader = DataLoader(Windows(4, 12), batch_size=2)
    run = trainer(tmp_path, max_steps=2, limit_val_batches=2, num_sanity_val_steps=0)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", ".*does not have many workers.*")
        run.fit(system, loader, loader)
    path = tmp_path / "last.ckpt"
    run.save_checkpoint(path)

    loaded = VARSystem.load_from_checkpoint(path, map_location="cpu")
    assert loaded.cfg == cfg and loaded.env == env and loaded.data_fingerprint == "abc123"
    assert torch.isfinite(loaded.stop_threshold)
    assert loaded.stop_threshold == system.stop_threshold
    assert to_dict(loaded.cfg) == loaded.hparams["cfg"]

    obs = random_window(3, 1).obs[:, 0]  # (3, 1, 42, 42) uint8
    phi = loaded.encode(obs)
    assert phi.shape == (3, D)
    assert torch.allclose(phi, system.encode(obs), atol=1e-6)
    assert loaded.at_goal(phi, phi).all()  # a view is at its own goal
    action, state = loaded.act(phi, phi.flip(0), torch.full((3,), -1), greedy=False)
    assert action.shape == (3,) and action.dtype == torch.int64 and state is not None
    action, state = loaded.act(phi, phi.flip(0), action, state, greedy=True)
    assert ((action >= 0) & (action < 4)).all()


def test_inverse_baseline_acts_through_the_inverse_model() -> None:
    system = VARSystem(FitConfig(model="inverse", dim=D))
    phi = system.encode(random_window(2, 1).obs[:, 0])
    logits, state = system.policy_step(phi, phi.flip(0), torch.tensor([-1, 2]))
    assert logits.shape == (2, 4) and state is None
    with pytest.raises(RuntimeError, match="not calibrated"):
        system.at_goal(phi, phi)


class RankWindows(Dataset):
    """Validation windows split unevenly by DDP rank (3 on rank 0, 1 on rank 1), no sampler."""

    def __init__(self, t: int) -> None:
        self.batch = random_window(4, t, seed=7)

    def _mine(self) -> list[int]:
        rank = torch.distributed.get_rank() if torch.distributed.is_initialized() else 0
        return [0, 1, 2] if rank == 0 else [3]

    def __len__(self) -> int:
        return len(self._mine())

    def __getitem__(self, i: int) -> Window:
        return Window(*(x[self._mine()[i]] for x in self.batch[:5]), cont=torch.tensor(False))


@pytest.fixture
def file_system_sharing() -> Iterator[None]:
    """Some sandboxes refuse the default fd sharing that ddp_spawn used to send the model."""
    before = torch.multiprocessing.get_sharing_strategy()
    torch.multiprocessing.set_sharing_strategy("file_system")
    yield
    torch.multiprocessing.set_sharing_strategy(before)


@pytest.mark.slow
@pytest.mark.usefixtures("file_system_sharing")
def test_threshold_gathers_every_rank_under_ddp(tmp_path: Path) -> None:
    # pose labels: the expected cut below labels the windows' pairs by their poses
    cfg = FitConfig(model="ours", loss="ntuple", dim=8, stop_pairs="pose")
    system = VARSystem(cfg)
    run = trainer(
        tmp_path,
        strategy="ddp_fork",  # forked: the ranks start without importing torch again (~8 s)
        devices=2,
        max_epochs=1,
        limit_train_batches=1,
        num_sanity_val_steps=0,
        use_distributed_sampler=False,
    )
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", ".*does not have many workers.*")
        run.fit(system, DataLoader(Windows(2, 12), batch_size=1), DataLoader(RankWindows(12)))
    # The weights came back from rank 0; the threshold must use the windows of both ranks.
    phi = system.state_model.phi(system._trunk(RankWindows(12).batch.obs.flatten(0, 1)))
    # batch_size 1: each batch is one window, so its pairs are the window's pairs
    per_window = [
        pose_pairs(w[None], p[None])
        for w, p in zip(phi.view(4, 13, -1).detach(), RankWindows(12).batch.pose, strict=True)
    ]
    near, far = (torch.cat(x) for x in zip(*per_window, strict=True))
    expected = far_rate_threshold(near, far, system.cfg.stop_far_rate)
    assert expected is not None
    assert system.stop_threshold.item() == pytest.approx(expected.threshold, abs=1e-5)
