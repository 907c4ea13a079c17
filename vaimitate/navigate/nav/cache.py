"""One cache for everything the nav agent derives from a dataset and a checkpoint.

Features, loop closures and the metric map take seconds to minutes on 70K frames and are the
same for every agent built on the same inputs, so they live in ``<dataset>/.cache`` under a key
of everything they depend on (``key``). Writes are atomic (a per-process temporary file, then a
rename): an interrupted run never leaves a truncated file, and two runs writing one entry do
not collide. Each kind keeps its ``keep`` most recently used entries (mtime), since every new
checkpoint or code change writes a new key.
"""

from __future__ import annotations

import hashlib
import os
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

Entry = np.ndarray | dict[str, np.ndarray]
"""what the cache holds: one array (``.npy``) or named arrays (``.npz``)"""

KEEP = 8
"""entries kept per kind: several checkpoints and settings side by side"""


def key(*parts: bytes | str) -> str:
    """A 16-hex-digit key of the parts (their sha256)."""
    h = hashlib.sha256()
    for p in parts:
        h.update(p.encode() if isinstance(p, str) else p)
    return h.hexdigest()[:16]


class Cache:
    """The ``.cache`` folder beside a dataset's shards."""

    def __init__(self, folder: Path, keep: int = KEEP):
        self.folder, self.keep = Path(folder) / ".cache", keep

    def path(self, kind: str, k: str, suffix: str = ".npy") -> Path:
        return self.folder / f"nav-{kind}-{k}{suffix}"

    def get(
        self, path: Path, compute: Callable[[], Entry], valid: Callable[[Entry], bool]
    ) -> Entry:
        """The entry at ``path`` when it loads and ``valid`` accepts it, else ``compute()``,
        saved there. A missing, truncated or damaged file is computed again."""
        found = self.load(path)
        if found is not None and valid(found):
            touch(path)
            return found
        out = compute()
        self.save(path, out)
        return out

    @staticmethod
    def load(path: Path) -> Entry | None:
        try:
            if path.suffix == ".npz":
                with np.load(path) as z:
                    return {name: z[name] for name in z.files}
            return np.load(path)
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
            return None

    def save(self, path: Path, entry: Entry) -> None:
        """Atomically, then the kind's least recently used entries beyond ``keep`` go."""
        if isinstance(entry, dict) != (path.suffix == ".npz"):
            raise ValueError(f"{path.name}: named arrays go to .npz, one array to .npy")
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp{path.suffix}")
        if isinstance(entry, dict):
            np.savez(tmp, **entry)
        else:
            np.save(tmp, entry)
        tmp.replace(path)
        prune(path, self.keep)


def kind_of(path: Path) -> str:
    """``nav-closures-<key>.npy`` -> ``nav-closures-``: the name up to its key."""
    return path.name[: path.name.rfind("-") + 1]


def touch(path: Path) -> None:
    """Mark an entry used now (its mtime); best effort."""
    try:
        os.utime(path)
    except OSError:
        pass


def prune(path: Path, keep: int) -> list[Path]:
    """Delete the entries of ``path``'s kind beyond the ``keep`` most recently used (``path``
    itself always stays). Returns the deleted paths."""
    kind = kind_of(path)
    if not kind or keep <= 0:
        return []
    others = [
        q
        for q in path.parent.glob(f"{kind}*{path.suffix}")
        if q != path and ".tmp." not in q.name and kind_of(q) == kind
    ]
    # newest first; a file another run deleted meanwhile sorts last and is skipped
    others.sort(key=lambda q: q.stat().st_mtime if q.exists() else 0.0, reverse=True)
    gone = []
    for q in others[keep - 1 :]:
        try:
            q.unlink()
            gone.append(q)
        except OSError:  # deleted by another run, or read-only data: leave it
            pass
    return gone
