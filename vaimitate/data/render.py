"""Pictures of a dataset: the room's top-down map with trajectories, a segment's contact sheet
and video."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import h5py
import matplotlib

matplotlib.use("Agg")  # files only: no display on a server

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from vaimitate.data.validate import require_sound  # noqa: E402
from vaimitate.sim.world import world_from_description  # noqa: E402

Layout = tuple[tuple[float, float], tuple[dict[str, Any], ...]]
_LAYOUTS: dict[str, Layout] = {}


def room_layout(env: dict[str, Any]) -> Layout:
    """The room's half-size and object footprints from a stored environment description, built
    once per description: a pybullet room takes ~0.4 s, and an evaluation draws one map per
    (method, episode)."""
    key = json.dumps(env, sort_keys=True, default=repr)
    if key not in _LAYOUTS:
        with world_from_description(env) as world:
            half = (float(world.room.half[0]), float(world.room.half[1]))
            _LAYOUTS[key] = half, tuple(dict(fp) for fp in world.room.footprints)
    return _LAYOUTS[key]


def room_axes(env: dict[str, Any], ax: plt.Axes) -> None:
    """Draw the room (walls and object footprints) from a stored environment description."""
    (hx, hy), footprints = room_layout(env)
    ax.add_patch(Rectangle((-hx, -hy), 2 * hx, 2 * hy, fill=False, lw=2, color="k"))
    for fp in footprints:
        ax.add_patch(
            Rectangle(
                (fp["xmin"], fp["ymin"]),
                fp["xmax"] - fp["xmin"],
                fp["ymax"] - fp["ymin"],
                color="0.6",
                alpha=0.8,
            )
        )
        ax.text(
            (fp["xmin"] + fp["xmax"]) / 2,
            (fp["ymin"] + fp["ymax"]) / 2,
            fp["name"],
            ha="center",
            va="center",
            fontsize=6,
        )
    ax.set_xlim(-hx - 0.2, hx + 0.2)
    ax.set_ylim(-hy - 0.2, hy + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_map(folder: Path, out: Path, max_shards: int = 8) -> Path:
    """Top-down map with the explored trajectories of the first shards, one colour a segment.

    Like every reader it refuses a damaged dataset (``require_sound``) before drawing anything.
    """
    checked = require_sound(folder)
    shards = checked.shards
    fig, ax = plt.subplots(figsize=(7, 7))
    room_axes(shards[0].env, ax)
    cmap = plt.get_cmap("tab20")
    k = 0
    for arr in checked.arrays[:max_shards]:
        for seg in np.unique(arr["segment"]):
            m = arr["segment"] == seg
            ax.plot(arr["pose"][m, 0], arr["pose"][m, 1], lw=0.7, color=cmap(k % 20))
            k += 1
        bumps = arr["collided"]
        ax.scatter(arr["pose"][bumps, 0], arr["pose"][bumps, 1], s=6, c="r", zorder=3)
    ax.set_title(
        f"{folder.name}: {k} segments of {min(len(shards), max_shards)} shards (red: bumps)"
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return out


def segment_frames(folder: Path, shard: int = 0, segment: int = 0) -> np.ndarray:
    """RGB frames (n, H, W, 3) uint8 of one segment of a sound dataset."""
    checked = require_sound(folder)
    by_index = {s.index: (s, a) for s, a in zip(checked.shards, checked.arrays, strict=True)}
    if shard not in by_index:
        raise FileNotFoundError(f"no complete shard {shard} in {folder}")
    info, arrays = by_index[shard]
    seg = arrays["segment"]
    idx = np.flatnonzero(seg == segment)
    if idx.size == 0:
        raise ValueError(f"shard {shard} has no segment {segment} (it has {seg.max() + 1})")
    with h5py.File(info.path, "r") as f:
        return f["rgb"][idx[0] : idx[-1] + 1]


def contact_sheet(frames: np.ndarray, out: Path, cols: int = 10, max_frames: int = 60) -> Path:
    """A grid of frames with their index, evenly sampled from the segment."""
    pick = np.linspace(0, len(frames) - 1, min(max_frames, len(frames))).round().astype(int)
    rows = int(np.ceil(len(pick) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(cols * 1.2, rows * 1.3), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, i in zip(axes.flat, pick, strict=False):
        ax.imshow(frames[i])
        ax.set_title(str(i), fontsize=6)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


def video(frames: np.ndarray, out: Path, fps: int = 8, scale: int = 3) -> Path:
    """An animated GIF of the frames (no ffmpeg needed), enlarged ``scale`` times."""
    import imageio.v3 as iio

    big = frames.repeat(scale, axis=1).repeat(scale, axis=2)
    out.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(out, list(big), duration=int(1000 / fps), loop=0)
    return out
