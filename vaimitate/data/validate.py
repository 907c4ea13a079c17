"""The checks a dataset must pass: the cheap ones at every read, all of them in `data validate`.

``check_dataset`` walks a folder once: the manifest (present, JSON, a shard list), every
shard against it (readable, complete, known schema, same dataset identity and environment,
listed, the cheap array checks of ``checks.read_checked``, checksum) and every listed shard
present. Readers (`fit`, `evaluate --agent nav`, `data render`) stop at the first problem
and print it as one line (``require_sound``); `data info` and `data validate` list them all.
`data validate` adds what needs every frame: blank frames, and checksums recomputed rather
than taken from the cache.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from vaimitate.data import schema
from vaimitate.data.checks import ChecksumCache, one_line, read_checked
from vaimitate.data.manifest import load_manifest
from vaimitate.data.shards import DatasetError, ShardError, ShardInfo, list_shards, read_info

__all__ = ["Checked", "DatasetError", "check_dataset", "check_frames", "require_sound", "validate"]


@dataclass
class Checked:
    """What ``check_dataset`` found: the sound shards (by index) with their small arrays and
    verified checksums, and one line per problem (none: the dataset is sound)."""

    folder: Path
    manifest: dict[str, Any] | None
    files: int
    shards: list[ShardInfo] = field(default_factory=list)
    arrays: list[dict[str, np.ndarray]] = field(default_factory=list)
    sums: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


def check_frames(path: Path) -> str | None:
    """The first blank frame of a shard, or None. Reads (decompresses) every frame."""
    with h5py.File(path, "r") as f:
        rgb = f["rgb"]
        for lo in range(0, rgb.shape[0], 256):  # block reads: chunk-aligned, bounded memory
            block = rgb[lo : lo + 256]
            flat = block.reshape(block.shape[0], -1)
            blank = np.flatnonzero(flat.min(1) == flat.max(1))
            if blank.size:
                return f"blank frame at index {lo + int(blank[0])}"
    return None


def _check_shard(
    path: Path,
    ref: dict[str, str],
    listed: dict[str, dict[str, Any]] | None,
    cache: ChecksumCache,
    deep: Callable[[Path], str | None] | None,
) -> tuple[ShardInfo, dict[str, np.ndarray], str]:
    """One shard's checks, in the order that names the cause best; a ShardError at the first."""
    info = read_info(path)
    name = path.name
    ref.setdefault("identity", info.identity)
    ref.setdefault("env", schema.dumps(info.env))
    if info.identity != ref["identity"]:
        raise ShardError(
            f"{name}: from another dataset (identity {info.identity[:12]}, "
            f"this dataset's is {ref['identity'][:12]})"
        )
    if schema.dumps(info.env) != ref["env"]:
        raise ShardError(f"{name}: environment differs from the other shards")
    if listed is not None and name not in listed:
        raise ShardError(f"{name}: not listed in {schema.MANIFEST}")
    arrays = read_checked(path, info)
    try:
        digest = cache.sha256(path)
        reason = deep(path) if deep else None
    except (OSError, KeyError) as e:
        raise ShardError(f"{name}: unreadable data ({one_line(e)})") from None
    if listed is not None and digest != listed[name]["sha256"]:
        raise ShardError(f"{name}: checksum differs from {schema.MANIFEST} (modified?)")
    if reason:
        raise ShardError(f"{name}: {reason}")
    return info, arrays, digest


def check_dataset(
    folder: Path,
    first_only: bool = False,
    deep: Callable[[Path], str | None] | None = None,
) -> Checked:
    """Every problem of the dataset in ``folder`` (only the first if ``first_only``).

    ``deep`` is an extra check per shard (validate's blank frames); with it, checksums are
    recomputed instead of read from the cache. The checksum cache is written only when the
    dataset is sound: on a damaged one nothing in the folder changes.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise DatasetError(f"dataset folder {folder} does not exist (run `vaimitate collect`)")
    paths = list_shards(folder)
    if not paths:
        raise DatasetError(f"no shards (shard-*.h5) in {folder}: run `vaimitate collect` first")
    out = Checked(folder, None, len(paths))
    try:
        out.manifest = load_manifest(folder)
    except DatasetError as e:
        if first_only:
            raise
        out.problems.append(str(e))
    listed = None
    ref: dict[str, str] = {}
    if out.manifest is not None:
        listed = {e["name"]: e for e in out.manifest["shards"]}
        if out.manifest.get("identity"):
            ref["identity"] = str(out.manifest["identity"])
        present = {p.name for p in paths}
        out.problems += [
            f"{n}: listed in {schema.MANIFEST} but missing" for n in listed if n not in present
        ]
    cache = ChecksumCache(folder, use=deep is None)
    found = []
    for path in paths:
        if first_only and out.problems:
            break
        try:
            found.append(_check_shard(path, ref, listed, cache, deep))
        except ShardError as e:
            out.problems.append(str(e))
    for info, arrays, digest in sorted(found, key=lambda t: t[0].index):
        out.shards.append(info)
        out.arrays.append(arrays)
        out.sums.append(digest)
    if not out.problems:
        cache.save(p.name for p in paths)
    return out


def require_sound(folder: Path) -> Checked:
    """The checked dataset, or a DatasetError with its first problem: what every reader runs."""
    checked = check_dataset(folder, first_only=True)
    if checked.problems:
        raise DatasetError(
            f"{checked.problems[0]} (`vaimitate data validate {folder}` lists every problem)"
        )
    return checked


def validate(folder: Path) -> tuple[list[str], int]:
    """(one-line problems, number of shards checked). No problems means the dataset is sound."""
    checked = check_dataset(folder, deep=check_frames)
    return checked.problems, checked.files
