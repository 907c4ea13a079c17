"""What every probe starts with: a checkpoint, its dataset, and the fit's train/val windows."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from vaimitate.config import NavConfig
from vaimitate.data.datamodule import WindowDataModule
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.system import VARSystem
from vaimitate.navigate.episodes import Episode, load_episodes
from vaimitate.navigate.nav_build import make_nav_agent


def parser() -> argparse.ArgumentParser:
    """``CHECKPOINT [--data DIR]``; a probe adds its own options."""
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    return ap


def load(args: argparse.Namespace) -> tuple[VARSystem, WindowDataModule]:
    """The checkpoint's system and the same split of windows its fit used."""
    system = load_system(args.checkpoint)
    dm = WindowDataModule(args.data, system.cfg)
    dm.setup("fit")
    return system, dm


def nav_run(run: Path, episodes: str) -> tuple[dict[str, Episode], dict[str, np.ndarray], list]:
    """An evaluate --out folder of one episode file: the episodes by name, their goal poses
    (for the report only) and the run's trials."""
    _, found = load_episodes(episodes)
    eps = {e.name: e for e in found}
    goals = {k: np.asarray(e.goal, np.float64) for k, e in eps.items()}
    return eps, goals, json.loads((Path(run) / "trials.json").read_text())


def in_frame(pose: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """(N, 3) [x, y, yaw rad] poses -> (N, 3) the same in the frame of ``origin``, (3,) or one
    per pose (N, 3): x ahead, y left, yaw counter-clockwise (not wrapped)."""
    d = pose[:, :2] - origin[..., :2]
    c, s = np.cos(origin[..., 2]), np.sin(origin[..., 2])
    return np.stack(
        [c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], pose[:, 2] - origin[..., 2]], 1
    )


def run_nav_config(run: Path) -> NavConfig:
    """The nav settings an evaluate --out folder ran with (its summary.json); keys it predates
    take their defaults, except the per-frame closure limit, off before it existed."""
    ran = json.loads((Path(run) / "summary.json").read_text())["config"]["nav"]
    known = {f.name for f in dataclasses.fields(NavConfig)}
    cfg = NavConfig(**{k: v for k, v in ran.items() if k in known})
    if "closures_per_frame" not in ran:
        cfg = dataclasses.replace(cfg, closures_per_frame=0)
    return cfg


def stop_run_parser(doc: str) -> argparse.ArgumentParser:
    """``CHECKPOINT RUN [--episodes dev]``: a checkpoint and its stop-disabled nav run."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("run", type=Path, help="a nav evaluate --out folder run with nav.stop_p=1.0")
    ap.add_argument("--episodes", default="dev")
    return ap


def runs_parser() -> argparse.ArgumentParser:
    """``CHECKPOINT RUN... --episodes FILE...``: nav runs of one checkpoint, a file for each."""
    ap = parser()
    ap.add_argument("runs", nargs="+", help="evaluate --out folders of this checkpoint")
    ap.add_argument("--episodes", nargs="+", required=True, help="each run's episode file")
    return ap


def run_map(ap: argparse.ArgumentParser, args: argparse.Namespace) -> tuple[np.ndarray, np.ndarray]:
    """The metric map of the agent the first run's settings build: (F, 3) poses and (F,) parts
    (one ``--episodes`` per run is checked first)."""
    if len(args.episodes) != len(args.runs):
        ap.error("give one --episodes name per run")
    system = load_system(args.checkpoint)
    agent = make_nav_agent(system, args.checkpoint, run_nav_config(args.runs[0]))
    return agent.map_pose, agent.map_part
