"""Shared fixtures: real worlds and real (tiny) datasets, built once per test session."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from vaimitate.config import CollectConfig, EnvConfig, NavConfig, from_dict, parse_overrides
from vaimitate.data.collect import collect
from vaimitate.learn.odometry import FORWARD
from vaimitate.sim.world import World

TINY = CollectConfig(steps=120, shard_size=40, seed=3)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The `slow` tests first (the order is otherwise kept): with two test processes, the long
    ones then start at once and the short ones fill the end, rather than one process running a
    20-second test alone at the end."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


@pytest.fixture(scope="session")
def world() -> World:
    w = World(EnvConfig())
    yield w
    w.close()


@pytest.fixture
def blocked_pose(world: World) -> tuple[float, float, float]:
    """A free pose of the default room whose forward move is blocked (facing a wall)."""
    for x in np.linspace(-2.0, 2.0, 41):
        for yaw in (0.0, np.pi / 2, np.pi, -np.pi / 2):
            for y in np.linspace(-2.0, 2.0, 41):
                if world.is_free(x, y, yaw):
                    world.robot.set_pose(x, y, yaw)
                    if world.step(FORWARD):
                        return float(x), float(y), float(yaw)
    raise AssertionError("no blocked pose found")


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """120 transitions in 3 shards, collected by two workers (read-only: copy to modify)."""
    out = tmp_path_factory.mktemp("tiny") / "data"
    collect(out, EnvConfig(), TINY, workers=2, warn=lambda m: None)
    return out


@pytest.fixture
def dataset_copy(tiny_dataset: Path, tmp_path: Path) -> Path:
    """A private copy of the tiny dataset that a test may damage."""
    dst = tmp_path / "data"
    shutil.copytree(tiny_dataset, dst)
    return dst


@pytest.fixture(scope="session")
def tiny_checkpoints(
    tiny_dataset: Path, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Path]:
    """last.ckpt of a one-epoch tiny fit of each model (ours, zsi, inverse)."""
    from vaimitate.config import FitConfig, load
    from vaimitate.learn.fit import fit

    cli_configs = Path(__file__).resolve().parents[1] / "configs" / "fit"
    base = load(FitConfig, cli_configs / "tiny.yaml", ["max_epochs=1"])
    runs = tmp_path_factory.mktemp("runs")
    out = {}
    for model in ("ours", "zsi", "inverse"):
        cfg = dataclasses.replace(base, model=model)
        run = fit(tiny_dataset, cfg, runs, name=model, progress=False)
        out[model] = run / "checkpoints" / "last.ckpt"
    return out


def nav_config(*sets: str) -> NavConfig:
    """A NavConfig from ``key=value`` settings, as ``--set nav.KEY=V`` gives them (the real
    loader: its groups, types and unknown-key errors)."""
    return from_dict(NavConfig, parse_overrides(list(sets)))
