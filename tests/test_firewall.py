"""The ground-truth firewall (vaimitate/truth.py): no agent reads a pose or the room's layout.

1. Every agent kind, and every kept ablation of the nav agent, runs a trial under the seal;
   agents that read the robot's pose, the room or the exploration's recorded poses raise
   (the positive controls: the seal can fail).
2. The recorded poses of a copy of the dataset replaced by other finite values, the manifest
   rebuilt, and the same fit run on it: the checkpoint's weights and threshold, and every action
   of a policy agent and of the nav agent, are those of the original. The fingerprint check is
   not bypassed: each checkpoint is used with its own dataset.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from tests.conftest import nav_config
from vaimitate.config import EvalConfig, FitConfig, load
from vaimitate.data.frames import load_catalog
from vaimitate.data.manifest import write_manifest
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.threshold import labelled_pairs
from vaimitate.navigate.agents import LearnedAgent, RandomAgent, Stopper
from vaimitate.navigate.episodes import Episode
from vaimitate.navigate.nav.build import make_nav_agent
from vaimitate.navigate.trials import run_trial
from vaimitate.sim.world import World
from vaimitate.truth import GroundTruthError, sealed

CFG = EvalConfig(max_steps=5, jitter_m=0.0, jitter_deg=0.0)
EPISODE = Episode("F", (0.0, 0.0, 0.0), (1.0, 0.5, 1.5))
ABLATIONS = (
    "execute=macro",
    "execute=replay",
    "closures=mutual",
    "goal.nodes=1",
    "graph.map_check=false",
    "stop.home_max=0",
    "stop.arrive_m=0",
    "stop.veto_m=0",
)


def agents(ckpts: dict[str, Path]) -> list:
    systems = {k: load_system(p) for k, p in ckpts.items()}
    out = [RandomAgent(Stopper(systems["ours"]))]
    out += [LearnedAgent(s, k) for k, s in systems.items()]
    out += [make_nav_agent(systems["ours"], ckpts["ours"], nav_config())]
    out += [make_nav_agent(systems["ours"], ckpts["ours"], nav_config(a)) for a in ABLATIONS]
    return out


def test_every_agent_runs_a_trial_under_the_seal(
    world: World, tiny_checkpoints: dict[str, Path]
) -> None:
    for agent in agents(tiny_checkpoints):
        t = run_trial(world, agent, EPISODE, 0, 0, CFG)
        assert t.steps + t.stopped >= 1, agent.name


class Peeking:
    """An agent that reads ground truth: the positive controls."""

    def __init__(self, read) -> None:
        self.name, self.read = "Peeking", read

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        pass

    def act(self, obs: np.ndarray) -> int:
        self.read()
        return 0


def test_an_agent_that_reads_ground_truth_raises(world: World, tiny_dataset: Path) -> None:
    cat = load_catalog(tiny_dataset)  # the evaluator's read, outside the seal: allowed
    assert cat.pose.shape == (len(cat.action), 3)
    for read, what in (
        (lambda: world.pose, "the robot's pose"),
        (lambda: world.robot.pose, "the robot's pose"),
        (lambda: world.room.half, "the room's layout"),
        (lambda: load_catalog(tiny_dataset).pose, "recorded poses"),
    ):
        with pytest.raises(GroundTruthError, match=what):
            run_trial(world, Peeking(read), EPISODE, 0, 0, CFG)
    with sealed("x"), pytest.raises(GroundTruthError):
        world.pose  # noqa: B018
    assert world.pose is not None  # the seal ends with its block


def _replace_poses(src: Path, dst: Path) -> None:
    """A copy of the dataset whose recorded poses are other finite values, manifest rebuilt."""
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns(".cache"))
    rng = np.random.default_rng(7)
    for shard in sorted(dst.glob("shard-*.h5")):
        with h5py.File(shard, "r+") as f:
            pose = f["pose"]
            pose[...] = rng.uniform(-9, 9, pose.shape).astype(pose.dtype)
    write_manifest(dst)


@pytest.mark.slow  # one more tiny fit (~20 s)
def test_actions_do_not_depend_on_the_recorded_poses(
    world: World, tiny_dataset: Path, tiny_checkpoints: dict[str, Path], tmp_path: Path
) -> None:
    from vaimitate.learn.fit import fit

    other = tmp_path / "data"
    _replace_poses(tiny_dataset, other)
    a, b = load_catalog(tiny_dataset), load_catalog(other)
    assert not np.allclose(a.pose, b.pose) and a.fingerprint != b.fingerprint
    assert np.array_equal(a.action, b.action) and np.array_equal(a.segment, b.segment)
    configs = Path(__file__).resolve().parents[1] / "configs" / "fit"
    cfg = dataclasses.replace(load(FitConfig, configs / "tiny.yaml", ["max_epochs=1"]))
    ckpt = fit(other, cfg, tmp_path / "runs", name="ours", progress=False)
    ckpt = ckpt / "checkpoints" / "last.ckpt"
    mine, theirs = load_system(tiny_checkpoints["ours"]), load_system(ckpt)
    for (name, x), (_, y) in zip(
        mine.state_dict().items(), theirs.state_dict().items(), strict=True
    ):
        assert torch.equal(x, y), name  # the stop threshold is one of the buffers
    for left, right in (
        (LearnedAgent(mine, "Ours"), LearnedAgent(theirs, "Ours")),
        (
            make_nav_agent(mine, tiny_checkpoints["ours"], nav_config()),
            make_nav_agent(theirs, ckpt, nav_config()),
        ),
    ):
        for k in range(2):
            t1, t2 = (run_trial(world, g, EPISODE, 0, k, CFG) for g in (left, right))
            assert t1.trajectory == t2.trajectory and t1.stopped == t2.stopped


def test_the_pose_labelled_threshold_reads_the_poses_and_the_default_does_not() -> None:
    """The positive control of the test above: with ``stop_pairs=pose`` other poses give other
    labels, with the default (``odometry``) the same."""
    rng = np.random.default_rng(0)
    phi = torch.nn.functional.normalize(torch.randn(4, 6, 8), dim=-1)
    action = torch.from_numpy(rng.integers(0, 4, (4, 5)))
    pose = torch.zeros(4, 6, 3)
    moved = torch.from_numpy(rng.uniform(-3, 3, (4, 6, 3))).float()
    assert FitConfig().stop_pairs == "odometry"
    for how, same in (("odometry", True), ("pose", False)):
        n1, _ = labelled_pairs(how, phi, pose, action, None, 0.5, 45.0)
        n2, _ = labelled_pairs(how, phi, moved, action, None, 0.5, 45.0)
        assert (n1.shape == n2.shape and torch.equal(n1, n2)) is same, how
