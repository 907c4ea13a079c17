"""The checks of one shard that every reader runs, and the cache that makes its checksum cheap.

``read_checked`` is what `fit`, `evaluate --agent nav`, `data render`, `data info` and
`data validate` all run on each shard (through ``validate.check_dataset``): datasets present,
shapes and dtypes, frame counts, action range, finite poses, segment ids. It reads only the
small arrays, never a frame, so it costs milliseconds a shard. One function, so a shard that
`data validate` rejects is never one that `fit` trains on, and both say it in the same words.

A shard's checksum needs every byte. ``ChecksumCache`` remembers it in
``.cache/checksums.json`` by (size, mtime_ns), so only shards changed since the last run are
hashed again. The file is only a cache: missing, truncated or foreign, it is ignored and rebuilt.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

import h5py
import numpy as np

from vaimitate.data import schema
from vaimitate.data.shards import ShardError, ShardInfo, sha256

CHECKSUMS = Path(".cache") / "checksums.json"
CHECKSUMS_FORMAT = "vaimitate-checksums"
SMALL = ("pose", "action", "segment", "collided")
VALID_ACTIONS = (-1, 0, 1, 2, 3)


def one_line(e: BaseException) -> str:
    """An exception as one line (h5py and numpy messages may hold newlines)."""
    return " ".join(str(e).split())


def _structure(f: h5py.File, info: ShardInfo) -> str | None:
    """The first problem with the datasets' presence, dtypes and shapes (metadata only)."""
    try:
        cam = info.env["config"]["camera"]
        frame = (int(cam["height"]), int(cam["width"]), 3)
    except (KeyError, TypeError, ValueError):
        return "malformed 'env' attribute (no camera size)"
    for name, spec in schema.FIELDS.items():
        if name not in f:
            return f"dataset '{name}' is missing"
        d = f[name]
        if not isinstance(d, h5py.Dataset):
            return f"'{name}' is not a dataset"
        tail = spec.tail if spec.tail is not None else frame
        if d.dtype != spec.dtype or d.shape[1:] != tail:
            dims = ", ".join(["N", *map(str, tail)])
            return f"'{name}' is {d.dtype}{list(d.shape)}, expected {spec.dtype}[{dims}]"
    n = f["action"].shape[0]
    if any(f[k].shape[0] != n for k in schema.FIELDS):
        return "datasets have different numbers of frames"
    if n == 0:
        return "no frames"
    return None


def _values(a: dict[str, np.ndarray], info: ShardInfo) -> str | None:
    """The first problem with the small arrays' values."""
    action, segment, pose = a["action"], a["segment"], a["pose"]
    if not np.isin(action, VALID_ACTIONS).all():
        return f"actions out of range: {sorted(set(action.tolist()) - set(VALID_ACTIONS))}"
    if not np.isfinite(pose).all():
        return f"non-finite poses ({int((~np.isfinite(pose)).any(1).sum())} frames)"
    if int((action >= 0).sum()) != info.transitions:
        return f"{int((action >= 0).sum())} transitions, attribute says {info.transitions}"
    if segment[0] != 0 or not np.isin(np.diff(segment), (0, 1)).all():
        return "segments are not contiguous ids from 0"
    ends = np.flatnonzero(action < 0)
    last_of_segment = np.flatnonzero(np.r_[np.diff(segment) != 0, True])
    if not np.array_equal(ends, last_of_segment):
        return "a segment does not end exactly at its one action -1"
    return None


def read_checked(path: Path, info: ShardInfo) -> dict[str, np.ndarray]:
    """The small arrays (pose, action, segment, collided) of a shard that passes every cheap
    check, or a ShardError naming the shard and its first problem."""
    arrays: dict[str, np.ndarray] = {}
    try:
        with h5py.File(path, "r") as f:
            problem = _structure(f, info)
            if problem is None:
                arrays = {n: f[n][()] for n in SMALL}
                problem = _values(arrays, info)
    except (OSError, KeyError, TypeError, ValueError) as e:  # a damaged chunk or header
        problem = f"unreadable data ({one_line(e)})"
    if problem:
        raise ShardError(f"{Path(path).name}: {problem}")
    return arrays


class ChecksumCache:
    """sha256 of shard files, remembered by (size, mtime_ns) in the dataset's ``.cache``."""

    def __init__(self, folder: Path, use: bool = True) -> None:
        self.path = Path(folder) / CHECKSUMS
        self.entries = self._read() if use else {}
        self.changed = False

    def _read(self) -> dict[str, tuple[int, int, str]]:
        try:
            raw = json.loads(self.path.read_bytes())
            if raw.get("format") != CHECKSUMS_FORMAT:
                return {}
            items = list(raw["shards"].items())
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return {}  # missing, truncated or not ours: every shard is hashed again
        out = {}
        for name, e in items:
            if (
                isinstance(e, list)
                and len(e) == 3
                and all(isinstance(v, int) for v in e[:2])
                and isinstance(e[2], str)
                and len(e[2]) == 64
            ):
                out[name] = (e[0], e[1], e[2])
        return out

    def sha256(self, path: Path) -> str:
        """The file's checksum: from the cache if its size and mtime are unchanged."""
        before = os.stat(path)
        key = (before.st_size, before.st_mtime_ns)
        hit = self.entries.get(path.name)
        if hit is not None and hit[:2] == key:
            return hit[2]
        digest = sha256(path)
        after = os.stat(path)
        if (after.st_size, after.st_mtime_ns) == key:  # not written to while we read it
            self.entries[path.name] = (*key, digest)
            self.changed = True
        return digest

    def save(self, names: Iterable[str]) -> None:
        """Write the entries of ``names`` (the shards now present) if anything changed."""
        keep = {n: list(self.entries[n]) for n in sorted(names) if n in self.entries}
        if not self.changed and len(keep) == len(self.entries):
            return
        try:  # atomic: a reader never sees half a file; two writers each write a whole one
            self.path.parent.mkdir(exist_ok=True)
            tmp = self.path.with_name(f"{self.path.name}.tmp-{os.getpid()}")
            tmp.write_text(json.dumps({"format": CHECKSUMS_FORMAT, "shards": keep}, indent=1))
            os.replace(tmp, self.path)
        except OSError:
            pass  # a read-only dataset folder is fine: the next run hashes again
