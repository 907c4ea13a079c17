"""The model's view of a dataset: greyscale 42x42 frames, in RAM or read from the shards.

Frames are converted once (RGB -> grey with INTER_AREA, as ``to_model_view``) and kept as uint8:
70,000 frames take 123 MB. The conversion is cached next to the shards, keyed by the dataset
fingerprint (the shards' identity and verified checksums), so the eight fits of a reproduction
decode the RGB once and a changed shard is never served from a stale cache. A dataset larger
than RAM is read window by window from the shards instead, each DataLoader worker opening the
files lazily (an h5py handle must not cross a fork).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from vaimitate.data.validate import require_sound
from vaimitate.sim.camera import MODEL_SIZE, to_model_view
from vaimitate.truth import guard

FRAME_BYTES = MODEL_SIZE * MODEL_SIZE


@dataclass
class Catalog:
    """Per-frame metadata of every complete shard, concatenated in shard order (F frames)."""

    paths: list[Path]
    offsets: np.ndarray
    """(S+1,) first global frame of each shard"""
    action: np.ndarray
    """(F,) int64"""
    segment: np.ndarray
    """(F,) int64 globally unique segment id"""
    recorded_pose: np.ndarray
    """(F, 3) float32, the recorded poses: read them through ``pose`` (guarded)"""
    env: dict
    fingerprint: str
    """sha256 of the shards' identity and verified checksums: same fingerprint, same bytes"""

    @property
    def pose(self) -> np.ndarray:
        """(F, 3) float32 the frames' recorded poses: ground truth of the exploration, for
        fit's diagnostics and the evaluator; refused while an agent acts (vaimitate/truth.py)."""
        guard("the exploration's recorded poses")
        return self.recorded_pose


def load_catalog(folder: Path) -> Catalog:
    """Check the dataset (``require_sound``: one-line DatasetError at its first problem) and
    collect the small arrays of every shard; the frames themselves are read later."""
    folder = Path(folder)
    checked = require_sound(folder)
    first = checked.shards[0]
    # the checksums were just verified against the files: the fingerprint names the contents
    h = hashlib.sha256(first.identity.encode())
    actions, segments, poses, offsets, seg_base = [], [], [], [0], 0
    for s, a, digest in zip(checked.shards, checked.arrays, checked.sums, strict=True):
        actions.append(a["action"].astype(np.int64))
        segments.append(a["segment"].astype(np.int64) + seg_base)
        poses.append(a["pose"])
        seg_base += int(a["segment"].max()) + 1
        offsets.append(offsets[-1] + len(a["action"]))
        h.update(f"{s.path.name}:{digest}".encode())
    return Catalog(
        paths=[s.path for s in checked.shards],
        offsets=np.asarray(offsets),
        action=np.concatenate(actions),
        segment=np.concatenate(segments),
        recorded_pose=np.concatenate(poses),
        env=first.env,
        fingerprint=h.hexdigest(),
    )


def available_ram() -> int:
    """Bytes of RAM available now (Linux), or a conservative 2 GiB elsewhere."""
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 2 << 30


class MemoryFrames:
    """All frames as one (F, 42, 42) uint8 array."""

    def __init__(self, cat: Catalog, cache_dir: Path | None):
        self.array = _cached_grey(cat, cache_dir)

    def get(self, lo: int, hi: int) -> np.ndarray:
        return self.array[lo:hi]


class DiskFrames:
    """Frames read from the shards on demand; handles opened lazily per process."""

    def __init__(self, cat: Catalog):
        self.paths, self.offsets = cat.paths, cat.offsets
        self._files: dict[int, h5py.File] = {}
        self._pid = -1

    def __getstate__(self) -> dict:
        return {"paths": self.paths, "offsets": self.offsets, "_files": {}, "_pid": -1}

    def get(self, lo: int, hi: int) -> np.ndarray:
        """Frames [lo, hi) of one shard (windows never cross shards)."""
        if self._pid != os.getpid():  # a fresh worker process: never reuse a parent's handle
            self._files, self._pid = {}, os.getpid()
        s = int(np.searchsorted(self.offsets, lo, side="right") - 1)
        f = self._files.get(s)
        if f is None:
            f = self._files[s] = h5py.File(self.paths[s], "r")
        base = int(self.offsets[s])
        return to_model_view(f["rgb"][lo - base : hi - base])


def cache_path(cat: Catalog, cache_dir: Path) -> Path:
    """Where the greyscale frames of ``cat`` are cached: named by its fingerprint, so a shard
    whose bytes changed (and whose manifest was rebuilt to accept it) gets a new cache."""
    return cache_dir / f"grey{MODEL_SIZE}-{cat.fingerprint[:16]}.npy"


def load_cache(path: Path, shape: tuple[int, ...], mmap: bool = False) -> np.ndarray | None:
    """The cached array at ``path`` if it is whole and has ``shape`` (uint8), else None.

    A truncated or foreign file (a killed writer, a full disk, a hand edit) is not an error:
    it is rebuilt. np.load raises ValueError or EOFError on a short file. ``mmap``: read
    back memory-mapped (read-only), for the 1.5 GB RGB cache.
    """
    try:
        arr = np.load(path, mmap_mode="r" if mmap else None)
    except (OSError, ValueError, EOFError):
        return None
    return arr if arr.shape == shape and arr.dtype == np.uint8 else None


def rgb_frames(cat: Catalog, cache_dir: Path | None) -> np.ndarray:
    """All frames as recorded, (F, H, W, 3) uint8 (``reach.encoder=rgb``), cached beside the
    shards like the grey ones and read back memory-mapped (1.5 GB for 70k frames at 84×84)."""
    with h5py.File(cat.paths[0], "r") as f:
        side = tuple(int(n) for n in f["rgb"].shape[1:])
    shape = (int(cat.offsets[-1]), *side)
    path = cache_dir / f"rgb-{cat.fingerprint[:16]}.npy" if cache_dir else None
    if path is not None and path.exists():
        arr = load_cache(path, shape, mmap=True)
        if arr is not None:
            return arr
    return _write_cache(cat, path, shape, lambda block: block)


def _cached_grey(cat: Catalog, cache_dir: Path | None) -> np.ndarray:
    shape = (int(cat.offsets[-1]), MODEL_SIZE, MODEL_SIZE)
    path = cache_path(cat, cache_dir) if cache_dir else None
    if path is not None and path.exists():
        arr = load_cache(path, shape)
        if arr is not None:
            return arr
    return _write_cache(cat, path, shape, to_model_view)


def _write_cache(cat: Catalog, path: Path | None, shape: tuple, convert) -> np.ndarray:
    """Every shard's frames through ``convert`` into one array, saved at ``path``."""
    out = np.empty(shape, dtype=np.uint8)
    for i, p in enumerate(cat.paths):
        with h5py.File(p, "r") as f:
            rgb = f["rgb"]
            lo = int(cat.offsets[i])
            for j in range(0, rgb.shape[0], 500):  # bounded memory per block
                block = rgb[j : j + 500]
                out[lo + j : lo + j + len(block)] = convert(block)
    if path is not None:
        try:  # a cache is a convenience: a read-only dataset folder is fine
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f"{path.stem}.tmp-{os.getpid()}.npy")
            np.save(tmp, out)
            os.replace(tmp, path)  # atomic: never a half-written cache under the real name
        except OSError:
            pass
    return out
