"""reach.encoder=pixels (and rgb): a pixel encoder trained for the gap bins, read by the whole
nav stack."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from tests.conftest import nav_config
from vaimitate.cli import app
from vaimitate.config import (
    CollectConfig,
    ConfigError,
    EnvConfig,
    EvalConfig,
    FitConfig,
    ReachConfig,
)
from vaimitate.data.collect import collect
from vaimitate.data.datamodule import segment_spans
from vaimitate.data.frames import MemoryFrames, load_catalog, rgb_frames
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.reach import unit_features
from vaimitate.learn.reach_fit import EncoderFit
from vaimitate.learn.reach_stage import embed, stage_frames, train_encoder
from vaimitate.learn.reach_trainer import ReachTrainers
from vaimitate.navigate.episodes import load_episodes
from vaimitate.navigate.nav.build import make_nav_agent
from vaimitate.navigate.trials import run_trial
from vaimitate.sim.world import world_from_description

runner = CliRunner()


@pytest.mark.parametrize("kind", ["pixels", "rgb"])
def test_the_pixel_encoder_learns_the_gap_bins(
    tiny_dataset: Path, kind: str, tmp_path: Path
) -> None:
    cat = load_catalog(tiny_dataset)
    frames = stage_frames(cat, None, kind)
    assert frames.shape[1:] == ((42, 42) if kind == "pixels" else (84, 84, 3))
    # batch 32: half the time of 64 (round 23), and seed 0 still passes the bound below
    c = {"hidden": 32, "encoder_batch": 32, "encoder_lr": 1e-3, "encoder": kind}

    def trained(steps: int, name: str) -> EncoderFit:
        cfg = FitConfig(dim=32, reach=ReachConfig(encoder_steps=steps, **c))
        trainers = ReachTrainers(tmp_path / name, "cpu", 1, progress=False)
        return train_encoder(frames, segment_spans(cat), cfg, 32, trainers)

    fitted = trained(120, "long")
    assert fitted.trained_encoder().rgb == (kind == "rgb")
    first, last = fitted.loss_report()  # the means of the first and the last 12 steps
    assert last < 0.8 * first, (first, last)
    e = embed(fitted.trained_encoder(), frames)
    assert e.shape == (len(frames), 32) and np.allclose(np.linalg.norm(e, axis=1), 1, atol=1e-5)
    one, two = trained(8, "one").trained_encoder(), trained(8, "two").trained_encoder()
    assert np.array_equal(embed(one, frames), embed(two, frames))  # same seed, same encoder
    assert not np.array_equal(embed(one, frames), e)  # and training moved it


def test_the_pixel_reach_stage_feeds_the_nav_stack(
    tiny_checkpoints: dict[str, Path], tiny_dataset: Path, tmp_path: Path
) -> None:
    ckpt = tiny_checkpoints["ours"]  # fit with the default reach stage: encoder=pixels
    assert json.loads((ckpt.parents[1] / "summary.json").read_text())["reach"]["encoder"] == (
        "pixels"
    )
    system = load_system(ckpt)
    assert system.reach_heads.encoder is not None
    agent = make_nav_agent(system, ckpt, nav_config(f"data={tiny_dataset}", "stop.p=1.0"))
    assert agent.name == "Ours-C-N+nav(pixels)"
    frames = MemoryFrames(load_catalog(tiny_dataset), None).array
    # a dataset frame seen as a view gets exactly its node's features: the pixel embedding
    for k in (0, 7, len(frames) - 1):
        assert np.allclose(agent.embed(frames[k]), agent.u[k], atol=1e-5)
    assert not np.allclose(agent.u[:8], unit_features(system, frames[:8]), atol=1e-2)  # not φ
    # the same checkpoint with heads on φ (reach.encoder=features): the stack reads φ
    run = tmp_path / "run"
    shutil.copytree(ckpt.parents[1], run)
    copy = run / "checkpoints" / "last.ckpt"
    args = ["fit", "--data", str(tiny_dataset), "--stage", "reach", "--resume", str(copy)]
    args += ["--config", "tiny"]  # tiny reach settings: the stage takes this call's reach.*
    res = runner.invoke(app, [*args, "--set", "reach.encoder=features"])
    assert res.exit_code == 0, res.output
    plain = load_system(copy)
    assert plain.reach_heads.encoder is None
    agent = make_nav_agent(plain, copy, nav_config(f"data={tiny_dataset}", "stop.p=1.0"))
    assert agent.name == "Ours-C-N+nav"
    assert np.allclose(agent.u[:8], unit_features(plain, frames[:8]), atol=1e-5)
    # heads saved before reach.encoder existed (no key) still load, as heads on φ
    blob = torch.load(copy, map_location="cpu", weights_only=False)
    del blob["reach"]["cfg"]["encoder"]
    torch.save(blob, copy)
    assert load_system(copy).reach_heads.encoder is None


def test_the_rgb_stack_sees_the_camera_frames(
    tiny_checkpoints: dict[str, Path], tiny_dataset: Path, tmp_path: Path
) -> None:
    """reach.encoder=rgb: the stage trains on the recorded RGB frames, the nav stack embeds its
    nodes and its views from them, and a trial in the real room hands the agent RGB views."""
    run = tmp_path / "run"
    shutil.copytree(tiny_checkpoints["ours"].parents[1], run)
    ckpt = run / "checkpoints" / "last.ckpt"
    args = ["fit", "--data", str(tiny_dataset), "--stage", "reach", "--resume", str(ckpt)]
    res = runner.invoke(app, [*args, "--config", "tiny", "--set", "reach.encoder=rgb"])
    assert res.exit_code == 0, res.output
    assert json.loads((run / "summary.json").read_text())["reach"]["encoder"] == "rgb"
    system = load_system(ckpt)
    agent = make_nav_agent(system, ckpt, nav_config(f"data={tiny_dataset}", "stop.p=1.0"))
    assert agent.reads_rgb and agent.name == "Ours-C-N+nav(rgb)"
    rgb = rgb_frames(load_catalog(tiny_dataset), None)
    for k in (0, 7, len(rgb) - 1):  # a dataset frame seen as a view gets its node's features
        assert np.allclose(agent.embed(rgb[k]), agent.u[k], atol=1e-5)
    seen: list[tuple] = []
    act = agent.act
    agent.act = lambda obs: seen.append(obs.shape) or act(obs)  # record, then the real act
    _, eps = load_episodes("default")
    cfg = EvalConfig(max_steps=3)
    with world_from_description(system.env) as world:
        trial = run_trial(world, agent, eps[0], 0, 0, cfg)
    assert trial.steps == 3 and seen == [(84, 84, 3)] * 3


def test_the_rgb_encoder_needs_the_default_camera(tmp_path: Path) -> None:
    out = tmp_path / "small"
    env = EnvConfig(camera=dataclasses.replace(EnvConfig().camera, width=64, height=64))
    collect(out, env, CollectConfig(steps=10, shard_size=10, seed=1), workers=1, warn=print)
    with pytest.raises(ConfigError, match="reads 84x84 RGB frames; this dataset's are 64x64"):
        stage_frames(load_catalog(out), None, "rgb")


@pytest.mark.parametrize("setting", ["reach.encoder=bogus", "reach.encoder_lr=0"])
def test_bad_encoder_settings_are_one_line(tiny_dataset: Path, setting: str) -> None:
    res = runner.invoke(app, ["fit", "--data", str(tiny_dataset), "--set", setting])
    assert res.exit_code != 0 and "reach.encoder" in res.output, res.output
    assert res.output.count("\n") == 1


def test_the_feature_distance_ablation_needs_heads_on_phi(
    tiny_checkpoints: dict[str, Path], tiny_dataset: Path, tmp_path: Path
) -> None:
    args = ["evaluate", "--agent", "nav", "--checkpoint", str(tiny_checkpoints["ours"])]
    args += ["--set", "nav.score=feature", "--set", f"nav.data={tiny_dataset}"]
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "x")])
    assert res.exit_code != 0 and "reach.encoder=features" in res.output, res.output
    assert len(res.output.strip().splitlines()) == 1
