"""What the probes share: a checkpoint with its dataset and the fit's train/val windows; the nav
agent a checkpoint builds (its metric map) and random goals in the room; the map's rigid fit into
the room (for the report only: no agent reads a recorded pose). Not a probe itself.

The nav stack is imported inside the functions that need it, so that a probe that does not use
it (and the tests of the probes' answer keys) loads without it.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from vaimitate.data.datamodule import WindowDataModule
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.system import VARSystem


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


def in_frame(pose: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """(N, 3) [x, y, yaw rad] poses -> (N, 3) the same in the frame of ``origin``, (3,) or one
    per pose (N, 3): x ahead, y left, yaw counter-clockwise (not wrapped)."""
    d = pose[:, :2] - origin[..., :2]
    c, s = np.cos(origin[..., 2]), np.sin(origin[..., 2])
    return np.stack(
        [c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], pose[:, 2] - origin[..., 2]], 1
    )


def probe_agent(checkpoint: Path) -> tuple:
    """(system, the default nav agent, its dataset's folder, its catalog, (F, 3) float64
    recorded poses: for diagnosis only). The agent's metric map is ``agent.metric_map``."""
    from vaimitate.config import NavConfig
    from vaimitate.data.frames import load_catalog
    from vaimitate.navigate.nav.build import data_folder, make_nav_agent

    system = load_system(checkpoint)
    agent = make_nav_agent(system, checkpoint, NavConfig())
    folder = data_folder(checkpoint, NavConfig())
    cat = load_catalog(folder)
    return system, agent, folder, cat, np.asarray(cat.pose, np.float64)


def align(est: np.ndarray, true: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """est, true: (N, 2) -> rotation (2, 2), est's mean, true's mean: true ≈ R (est - me) + mt."""
    me, mt = est.mean(0), true.mean(0)
    u, _, vt = np.linalg.svd((est - me).T @ (true - mt))
    d = np.sign(np.linalg.det(u @ vt))  # a rotation, not a reflection
    r = (u @ np.diag([1.0, d]) @ vt).T
    return r, me, mt


def map_fits(pose: np.ndarray, part: np.ndarray, truth: np.ndarray, least: int = 100) -> dict:
    """pose: (F, 3) the map, part: (F,) its parts, truth: (F, 3) recorded poses -> {part: its
    rigid fit into the room (``align``)}, for the parts of at least ``least`` frames."""
    out = {}
    for p in np.unique(part):
        on = np.flatnonzero(part == p)
        if len(on) >= least:
            out[p] = align(pose[on, :2], truth[on, :2])
    return out


def goal_parser(doc: str) -> argparse.ArgumentParser:
    """``CHECKPOINT --n --seed --avoid --at-frames``: the random-goal probes' options."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--avoid", nargs="*", default=["default", "extended"])
    ap.add_argument("--at-frames", action="store_true", help="positive control")
    return ap


def draw_goals(world, args: argparse.Namespace, poses: np.ndarray) -> list[tuple]:
    """``args.n`` goal poses: random free ones, none within 0.5 m of a start or goal of the
    ``--avoid`` files, or (``--at-frames``, the positive control) recorded frames' poses."""
    from vaimitate.navigate.episodes import load_episodes

    rng = np.random.default_rng(args.seed)
    if args.at_frames:
        return [tuple(poses[i]) for i in rng.choice(len(poses), args.n, replace=False)]
    avoid = [p for name in args.avoid for e in load_episodes(name)[1] for p in (e.start, e.goal)]
    out: list[tuple] = []
    while len(out) < args.n:
        p = world.random_free_pose(rng)
        if all(math.hypot(p[0] - q[0], p[1] - q[1]) >= 0.5 for q in avoid):
            out.append(p)
    return out


def goal_kind(args: argparse.Namespace) -> str:
    """What the goals are, for a probe's first line."""
    return "exploration frames' poses (positive control)" if args.at_frames else "random poses"


def order_counts(order, truth, goal, pose, part, fits, success_m, success_deg) -> np.ndarray:
    """order: (K,) candidates best first -> (4,) int: its first node in the success region,
    any of its first 5, all of them, and the goal's place from the first 5 (the agent's rule)
    more than ``success_m`` from the goal in the room (1 where its part has no fit)."""
    from vaimitate.navigate.diagnosis import pose_error
    from vaimitate.navigate.nav.goal import goal_place

    m, deg = pose_error(truth[order[:5]], goal)
    ok = (m <= success_m) & (deg <= success_deg)
    far = True
    if part[order[0]] in fits:
        r, me, mt = fits[part[order[0]]]
        xy = r @ (goal_place(pose, part, list(order[:5]))[:2] - me) + mt
        far = bool(np.hypot(*(xy - goal[:2])) > success_m)
    return np.array([ok[0], ok.any(), ok.all(), far], int)


def print_counts(label: str, width: int, counts: dict[str, np.ndarray], n: int) -> None:
    """The table of ``order_counts`` summed over n goals, with Wilson intervals."""
    from vaimitate.navigate.trials import wilson

    head = ("first in", "any of 5 in", "all 5 in", "place > 0.5 m")
    print(f"{label:<{width}}" + "".join(f"{h:>22}" for h in head))
    for name, row in counts.items():
        cells = [f"{c:4d}/{n} [{wilson(c, n)[0]:.2f}, {wilson(c, n)[1]:.2f}]" for c in row]
        print(f"{name:<{width}}" + "".join(f"{c:>22}" for c in cells))
