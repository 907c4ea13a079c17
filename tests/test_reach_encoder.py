"""reach.encoder=pixels: a pixel encoder trained for the gap bins, read by the whole nav stack."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from vaimitate.cli import app
from vaimitate.config import NavConfig, ReachConfig
from vaimitate.data.datamodule import segment_spans
from vaimitate.data.frames import MemoryFrames, load_catalog
from vaimitate.learn.fit import load_system
from vaimitate.learn.reach import unit_features
from vaimitate.learn.reach_stage import embed, train_encoder
from vaimitate.navigate.nav_build import make_nav_agent

runner = CliRunner()


def test_the_pixel_encoder_learns_the_gap_bins(tiny_dataset: Path) -> None:
    cat = load_catalog(tiny_dataset)
    frames = MemoryFrames(cat, None).array
    cfg = ReachConfig(hidden=32, encoder_steps=120, encoder_batch=64, encoder_lr=1e-3)
    encoder, losses = train_encoder(frames, segment_spans(cat), cfg, seed=0, dim=32)
    assert len(losses) == 120
    assert np.mean(losses[-20:]) < 0.8 * np.mean(losses[:20]), (losses[:5], losses[-5:])
    e = embed(encoder, frames)
    assert e.shape == (len(frames), 32) and np.allclose(np.linalg.norm(e, axis=1), 1, atol=1e-5)
    short = ReachConfig(hidden=32, encoder_steps=8, encoder_batch=64, encoder_lr=1e-3)
    one, _ = train_encoder(frames, segment_spans(cat), short, seed=0, dim=32)
    two, _ = train_encoder(frames, segment_spans(cat), short, seed=0, dim=32)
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
    agent = make_nav_agent(system, ckpt, NavConfig(data=str(tiny_dataset), stop_p=1.0))
    assert agent.name == "Ours-C-N+nav(pixels)"
    frames = MemoryFrames(load_catalog(tiny_dataset), None).array
    # a dataset frame seen as a view gets exactly its node's features: the pixel embedding
    for k in (0, 7, len(frames) - 1):
        assert np.allclose(agent._unit(frames[k]), agent.u[k], atol=1e-5)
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
    agent = make_nav_agent(plain, copy, NavConfig(data=str(tiny_dataset), stop_p=1.0))
    assert agent.name == "Ours-C-N+nav"
    assert np.allclose(agent.u[:8], unit_features(plain, frames[:8]), atol=1e-5)
    # heads saved before reach.encoder existed (no key) still load, as heads on φ
    blob = torch.load(copy, map_location="cpu", weights_only=False)
    del blob["reach"]["cfg"]["encoder"]
    torch.save(blob, copy)
    assert load_system(copy).reach_heads.encoder is None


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
