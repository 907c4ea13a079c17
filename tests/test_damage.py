"""Damaged copies of the tiny dataset, fed to every command that reads shards (issue 10).

Each damage is made to a private copy. `fit`, `data render` and `evaluate --agent nav` must
refuse it with one line naming the file and the problem and exit 2; `data info` prints what it
can, names the problem and exits 2; `data validate` names it too (exit 1, as it always did).
None of them may change a byte in the dataset folder. The checks run before any training, so
refusing costs well under a second a command; only the healthy controls train.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from vaimitate.cli import app
from vaimitate.config import CollectConfig, EnvConfig
from vaimitate.data import checks, schema
from vaimitate.data.collect import collect
from vaimitate.data.frames import MemoryFrames, cache_path, load_catalog
from vaimitate.data.manifest import write_manifest
from vaimitate.data.validate import DatasetError
from vaimitate.learn.checkpoint import load_system
from vaimitate.sim.camera import to_model_view

runner = CliRunner()
SHARD = "shard-00001.h5"  # the middle one: neither the first nor the last shard is special


def snapshot(folder: Path) -> dict[str, tuple[int, str]]:
    """{relative path: (size, sha256)} of every file under ``folder``, hidden ones included."""
    return {
        str(p.relative_to(folder)): (p.stat().st_size, hashlib.sha256(p.read_bytes()).hexdigest())
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def edit(name: str, change: Callable[[h5py.File], None]) -> Callable[[Path], None]:
    def damage(folder: Path) -> None:
        with h5py.File(folder / name, "r+") as f:
            change(f)

    return damage


def replace(name: str, data: Callable[[h5py.File], np.ndarray]) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        new = data(f)
        del f[name]
        f[name] = new

    return change


def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _set(name: str, index: object, value: object) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        f[name][index] = value

    return change


@pytest.fixture(scope="module")
def foreign_shard(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """shard-00001.h5 of another dataset: the same room and sizes, seed 4 instead of 3."""
    out = tmp_path_factory.mktemp("foreign") / "data"
    collect(
        out,
        EnvConfig(),
        CollectConfig(steps=80, shard_size=40, seed=4),
        shard_range=(1, 2),
        warn=lambda m: None,
    )
    return out / SHARD


DAMAGE: dict[str, tuple[Callable[[Path], None], str]] = {
    "truncated shard": (
        lambda d: truncate(d / SHARD),
        f"{SHARD}: not a readable HDF5 file (truncated or corrupt)",
    ),
    "not hdf5": (
        lambda d: (d / SHARD).write_text("not a shard"),
        f"{SHARD}: not a readable HDF5 file (truncated or corrupt)",
    ),
    "rgb missing": (
        edit(SHARD, lambda f: f.__delitem__("rgb")),
        f"{SHARD}: dataset 'rgb' is missing",
    ),
    "wrong shape": (
        edit(SHARD, replace("pose", lambda f: f["pose"][:, :2])),
        f"{SHARD}: 'pose' is float32[{{n}}, 2], expected float32[N, 3]",
    ),
    "wrong dtype": (
        edit(SHARD, replace("action", lambda f: f["action"][()].astype(np.float32))),
        f"{SHARD}: 'action' is float32[{{n}}], expected int8[N]",
    ),
    "action out of range": (
        edit(SHARD, _set("action", 0, 7)),
        f"{SHARD}: actions out of range: [7]",
    ),
    "nan poses": (edit(SHARD, _set("pose", slice(None), np.nan)), f"{SHARD}: non-finite poses"),
    "segment ids": (
        edit(SHARD, _set("segment", slice(None), 1)),
        f"{SHARD}: segments are not contiguous ids from 0",
    ),
    "modified after collection": (
        edit(SHARD, _set("pose", (0, 0), 0.123)),
        f"{SHARD}: checksum differs from manifest.json (modified?)",
    ),
    "listed shard missing": (
        lambda d: (d / SHARD).unlink(),
        f"{SHARD}: listed in manifest.json but missing",
    ),
    "unlisted shard": (
        lambda d: shutil.copy2(d / "shard-00002.h5", d / "shard-00003.h5"),
        "shard-00003.h5: not listed in manifest.json",
    ),
    "manifest missing": (
        lambda d: (d / schema.MANIFEST).unlink(),
        "manifest.json: missing, so the shards' checksums cannot be verified; rerun the "
        "`vaimitate collect --out",
    ),
    "manifest not json": (
        lambda d: truncate(d / schema.MANIFEST),
        "manifest.json: not valid JSON at line",
    ),
    "manifest not a manifest": (
        lambda d: (d / schema.MANIFEST).write_text("[1, 2]"),
        "manifest.json: not a vaimitate manifest",
    ),
}


def damaged(folder: Path, kind: str, foreign: Path | None = None) -> str:
    """Damage ``folder`` in the way ``kind`` names; returns the expected problem text."""
    if kind == "shard from another dataset":
        assert foreign is not None
        shutil.copy2(foreign, folder / SHARD)
        return f"{SHARD}: from another dataset (identity "
    change, message = DAMAGE[kind]
    n = {
        e["name"]: e["frames"] for e in json.loads((folder / schema.MANIFEST).read_text())["shards"]
    }
    change(folder)
    return message.format(n=n[SHARD])


KINDS = [*DAMAGE, "shard from another dataset"]


def fit_args(folder: Path, runs: Path) -> list[str]:
    return ["fit", "--data", str(folder), "--config", "tiny", "--max-epochs", "1"] + [
        "--runs",
        str(runs),
        "--name",
        "r",
    ]


def refused(args: list[str], message: str, code: int = 2) -> list[str]:
    """Run a command that must refuse; returns its lines on stderr."""
    res = runner.invoke(app, args)
    assert res.exit_code == code, (res.exit_code, res.output)
    assert "Traceback" not in res.output
    lines = res.stderr.strip().splitlines()
    assert lines and message in lines[0], (message, res.output)
    return lines


@pytest.mark.parametrize("kind", KINDS)
def test_every_reader_refuses_damage(
    kind: str, dataset_copy: Path, foreign_shard: Path, tmp_path: Path
) -> None:
    message = damaged(dataset_copy, kind, foreign_shard)
    before = snapshot(dataset_copy)
    runs = tmp_path / "runs"
    res = runner.invoke(app, fit_args(dataset_copy, runs))
    assert res.exit_code == 2 and "Traceback" not in res.output, res.output
    assert len(res.output.strip().splitlines()) == 1, res.output  # one line, nothing else
    assert message in res.stderr and res.stderr.startswith("error: "), res.stderr
    assert not runs.exists()  # refused before the run folder is made
    render = ["data", "render", str(dataset_copy), "--out", str(tmp_path / "fig")]
    assert len(refused(render, message)) == 1 and not (tmp_path / "fig").exists()
    assert len(refused(["data", "info", str(dataset_copy)], message)) == 1
    validate = refused(["data", "validate", str(dataset_copy)], message, code=1)
    assert validate[0] in res.stderr  # read time and validate say the same thing
    assert snapshot(dataset_copy) == before


def test_healthy_copy_passes_the_same_checks(dataset_copy: Path) -> None:
    (dataset_copy / checks.CHECKSUMS).unlink(missing_ok=True)
    before = snapshot(dataset_copy)
    res = runner.invoke(app, ["data", "info", str(dataset_copy)])
    assert res.exit_code == 0 and res.stderr == "", res.output
    assert "3 sound of 3, 0 problems, 0 not collected yet" in " ".join(res.stdout.split())
    assert runner.invoke(app, ["data", "validate", str(dataset_copy)]).exit_code == 0
    after = snapshot(dataset_copy)
    assert set(after) - set(before) == {str(checks.CHECKSUMS)}  # the one file a sound run writes
    assert all(after[k] == v for k, v in before.items())
    assert len(load_catalog(dataset_copy).paths) == 3


def test_checksums_are_hashed_once_then_only_when_a_shard_changes(
    dataset_copy: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[str] = []
    real = checks.sha256
    monkeypatch.setattr(checks, "sha256", lambda p: calls.append(p.name) or real(p))
    (dataset_copy / checks.CHECKSUMS).unlink(missing_ok=True)
    fingerprint = load_catalog(dataset_copy).fingerprint
    assert len(calls) == 3
    assert load_catalog(dataset_copy).fingerprint == fingerprint and len(calls) == 3  # free
    path = dataset_copy / "shard-00000.h5"
    os.utime(path, ns=(path.stat().st_atime_ns, path.stat().st_mtime_ns + 1000))
    assert load_catalog(dataset_copy).fingerprint == fingerprint and calls[3:] == [path.name]
    truncate(dataset_copy / checks.CHECKSUMS)  # a damaged cache is ignored and rebuilt
    assert load_catalog(dataset_copy).fingerprint == fingerprint and len(calls) == 7
    saved = json.loads((dataset_copy / checks.CHECKSUMS).read_text())
    assert sorted(saved["shards"]) == [f"shard-0000{i}.h5" for i in range(3)]


def test_truncated_frames_cache_is_rebuilt(dataset_copy: Path) -> None:
    cat = load_catalog(dataset_copy)
    cache = dataset_copy / ".cache"
    expect = MemoryFrames(cat, cache).array
    truncate(cache_path(cat, cache))
    np.testing.assert_array_equal(MemoryFrames(cat, cache).array, expect)
    np.testing.assert_array_equal(np.load(cache_path(cat, cache)), expect)  # whole again


def test_changed_shard_gets_a_new_frames_cache(dataset_copy: Path) -> None:
    cache = dataset_copy / ".cache"
    old = load_catalog(dataset_copy)
    before = MemoryFrames(old, cache).array.copy()
    path = dataset_copy / "shard-00000.h5"
    with h5py.File(path, "r+") as f:
        f["rgb"][5] = 255 - f["rgb"][5]
        changed = to_model_view(f["rgb"][5:6])
    with pytest.raises(DatasetError, match="shard-00000.h5: checksum differs"):
        load_catalog(dataset_copy)  # the stale cache is never reached
    write_manifest(dataset_copy)  # accept the new bytes, as a rerun of `collect` would
    new = load_catalog(dataset_copy)
    assert new.fingerprint != old.fingerprint
    assert cache_path(new, cache) != cache_path(old, cache)
    after = MemoryFrames(new, cache).array
    np.testing.assert_array_equal(after[5:6], changed)
    assert not np.array_equal(after[5], before[5])
    np.testing.assert_array_equal(np.delete(after, 5, 0), np.delete(before, 5, 0))
    assert cache_path(new, cache).exists()


@pytest.fixture(scope="module")
def healthy_run(tiny_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The positive control: `fit` on a healthy copy whose two caches were truncated trains,
    and rebuilds both caches whole. Returns the run's last.ckpt."""
    folder = tmp_path_factory.mktemp("healthy") / "data"
    shutil.copytree(tiny_dataset, folder)
    cat = load_catalog(folder)
    MemoryFrames(cat, folder / ".cache")
    truncate(folder / checks.CHECKSUMS)
    truncate(cache_path(cat, folder / ".cache"))
    runs = folder.parent / "runs"
    res = runner.invoke(app, fit_args(folder, runs))
    assert res.exit_code == 0, res.output
    assert len(checks.ChecksumCache(folder).entries) == 3
    assert np.load(cache_path(cat, folder / ".cache")).shape == (int(cat.offsets[-1]), 42, 42)
    return runs / "r" / "checkpoints" / "last.ckpt"


@pytest.mark.slow
def test_healthy_copy_fits_and_rebuilds_damaged_caches(healthy_run: Path) -> None:
    assert healthy_run.is_file()
    # with its reach stage: `evaluate --agent nav` below is refused for the data, nothing else
    assert load_system(healthy_run).reach_heads is not None


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["truncated shard", "nan poses", "manifest missing"])
def test_evaluate_nav_refuses_damage(
    kind: str, healthy_run: Path, dataset_copy: Path, tmp_path: Path
) -> None:
    message = damaged(dataset_copy, kind)
    before = snapshot(dataset_copy)
    args = ["evaluate", "--agent", "nav", "--checkpoint", str(healthy_run)]
    args += ["--set", f"nav.data={dataset_copy}", "--out", str(tmp_path / "eval")]
    assert len(refused(args, message)) == 1
    assert snapshot(dataset_copy) == before and not (tmp_path / "eval").exists()
