"""reach.encoder=trunk: the pixel encoder starts from the checkpoint's state-network trunk."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import torch
from typer.testing import CliRunner

from vaimitate.cli import app
from vaimitate.data.frames import MemoryFrames, load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.models.reach import PixelEncoder, start_from_trunk
from vaimitate.models.state_net import frames_to_float

runner = CliRunner()


@pytest.mark.parametrize("model", ["ours", "zsi", "inverse"])
def test_the_encoder_starts_with_the_state_networks_trunk_maps(
    tiny_checkpoints: dict[str, Path], tiny_dataset: Path, model: str
) -> None:
    system = load_system(tiny_checkpoints[model])
    frames = torch.from_numpy(MemoryFrames(load_catalog(tiny_dataset), None).array[:16])
    encoder = PixelEncoder(system.cfg.dim)
    start_from_trunk(encoder, system.state_model)
    ours = encoder.net[:4](frames[:, None].float() / 127.5 - 1.0)  # conv, ELU, conv, ELU
    convs = [m for m in system.state_model.modules() if isinstance(m, torch.nn.Conv2d)][:2]
    theirs = frames_to_float(frames[:, None])
    for conv in convs:
        theirs = torch.nn.functional.elu(conv(theirs))
    assert ours.shape == (16, 32, 11, 11)
    assert torch.allclose(ours, theirs, atol=1e-5)  # the same maps, border included
    with pytest.raises(ValueError, match="no trunk"):
        start_from_trunk(PixelEncoder(8, rgb=True), system.state_model)


def test_a_trunk_reach_stage_feeds_the_nav_agent(
    tiny_checkpoints: dict[str, Path], tiny_dataset: Path, tmp_path: Path
) -> None:
    shutil.copytree(tiny_checkpoints["ours"].parents[1], tmp_path / "run")
    ckpt = tmp_path / "run" / "checkpoints" / "last.ckpt"
    args = ["fit", "--data", str(tiny_dataset), "--stage", "reach", "--resume", str(ckpt)]
    res = runner.invoke(app, [*args, "--config", "tiny", "--set", "reach.encoder=trunk"])
    assert res.exit_code == 0, res.output
    heads = load_system(ckpt).reach_heads
    assert heads.encoder is not None and not heads.encoder.rgb
