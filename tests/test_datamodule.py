"""Goal-relabelled windows over real shards: contiguity, goals, splits, loaders."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from vaimitate.config import FitConfig
from vaimitate.data.datamodule import (
    WindowDataModule,
    fewest_windows,
    segment_spans,
    split_segments,
    window_starts,
)
from vaimitate.data.frames import load_catalog
from vaimitate.data.manifest import write_manifest
from vaimitate.data.validate import DatasetError
from vaimitate.sim.camera import to_model_view

CFG = FitConfig(window=12, batch_size=4, val_fraction=0.2, dim=32)


def module(folder: Path, **kw: object) -> WindowDataModule:
    dm = WindowDataModule(folder, dataclasses.replace(CFG, **kw))
    dm.setup("fit")
    return dm


def test_windows_stay_in_one_segment_and_goal_is_the_last_frame(tiny_dataset: Path) -> None:
    dm = module(tiny_dataset)
    cat = dm.cat
    ds = dm.train_dataloader().dataset
    assert len(ds) > 0
    for i in range(len(ds)):
        lo = int(ds.starts[i])
        w = ds[i]
        assert w.obs.shape == (13, 1, 42, 42) and w.obs.dtype == torch.uint8
        assert len(set(cat.segment[lo : lo + 13].tolist())) == 1  # never crosses a segment
        assert (w.action >= 0).all() and (w.action < 4).all()
        assert torch.equal(w.goal, w.obs[-1])
        assert torch.equal(w.prev_action[1:], w.action[:-1])
        first = lo == 0 or cat.segment[lo - 1] != cat.segment[lo]
        assert int(w.prev_action[0]) == (-1 if first else int(cat.action[lo - 1]))


def test_frames_are_the_shards_rgb_in_grey(tiny_dataset: Path) -> None:
    dm = module(tiny_dataset)
    with h5py.File(dm.cat.paths[0]) as f:
        expect = to_model_view(f["rgb"][:5])
    np.testing.assert_array_equal(dm.frames.get(0, 5), expect)


def test_split_is_by_segment_disjoint_and_seeded(tiny_dataset: Path) -> None:
    dm = module(tiny_dataset)
    assert set(dm.train_seg).isdisjoint(dm.val_seg)
    assert len(dm.train_seg) + len(dm.val_seg) == len(segment_spans(dm.cat))
    again = module(tiny_dataset)
    assert np.array_equal(dm.val_seg, again.val_seg)
    tr, va = split_segments(50, 0.2, seed=1)
    tr2, va2 = split_segments(50, 0.2, seed=2)
    assert len(va) == 10 and not np.array_equal(va, va2)


def test_epochs_cut_different_windows_each_deterministic() -> None:
    spans = np.array([[0, 100], [101, 45]])
    a = window_starts(spans, 20, np.random.default_rng([0, 0]))
    b = window_starts(spans, 20, np.random.default_rng([0, 1]))
    assert np.array_equal(a, window_starts(spans, 20, np.random.default_rng([0, 0])))
    assert not np.array_equal(a, b)
    for s in (a, b):  # non-overlapping, inside the spans
        assert (np.diff(s[s < 101]) == 20).all() and s[s < 101].max() + 20 <= 100


def test_disk_and_memory_and_workers_give_the_same_batches(tiny_dataset: Path) -> None:
    ref = next(iter(module(tiny_dataset, in_memory="always").val_dataloader()))
    for kw in (
        {"in_memory": "never"},
        {"in_memory": "never", "num_workers": 2},
        {"in_memory": "always", "num_workers": 2},
    ):
        got = next(iter(module(tiny_dataset, **kw).val_dataloader()))
        for a, b in zip(ref, got, strict=True):
            assert torch.equal(a, b), kw


def test_bad_datasets_are_clear_errors(tmp_path: Path, tiny_dataset: Path) -> None:
    with pytest.raises(DatasetError, match="does not exist"):
        WindowDataModule(tmp_path / "none", CFG)
    tmp_path.joinpath("empty").mkdir()
    with pytest.raises(DatasetError, match="no shards"):
        WindowDataModule(tmp_path / "empty", CFG)
    with pytest.raises(DatasetError, match="too small for one batch"):
        WindowDataModule(tiny_dataset, dataclasses.replace(CFG, window=500))
    with pytest.raises(ValueError, match="unknown in_memory"):
        WindowDataModule(tiny_dataset, dataclasses.replace(CFG, in_memory="sometimes"))
    with pytest.raises(ValueError, match="unknown goal 'random'"):
        WindowDataModule(tiny_dataset, dataclasses.replace(CFG, goal="random"))


def test_the_fewest_windows_are_those_of_the_worst_offset() -> None:
    """The size check counts the windows the unluckiest random offset leaves (an epoch with
    fewer windows than a batch trains nothing), checked against every offset by brute force."""
    T, rng = 20, np.random.default_rng(0)
    spans = np.stack([np.arange(9) * 1000, [12, 20, 21, 39, 40, 41, 59, 60, 176]], 1)
    worst = 0
    for n in spans[:, 1]:
        counts = [len(range(off, n - T + 1, T)) for off in range(min(T, max(n - T + 1, 1)))]
        worst += min(counts) if n >= T else 0
    # by hand, span by span: 0, 1, 1, 1, 1 (40 at offset 1), 1, 2, 2, 7 (176 at offset 19)
    assert fewest_windows(spans, T) == worst == 16
    assert len(window_starts(spans, T, None)) == 20  # offset 0: 0, 1, 1, 1, 2, 2, 2, 3, 8
    for _ in range(50):  # no random offset gives fewer
        assert len(window_starts(spans, T, rng)) >= worst


def test_fingerprint_changes_with_the_data(tiny_dataset: Path, dataset_copy: Path) -> None:
    assert load_catalog(tiny_dataset).fingerprint == load_catalog(dataset_copy).fingerprint
    (dataset_copy / "shard-00002.h5").unlink()
    with pytest.raises(DatasetError, match="shard-00002.h5: listed in manifest.json but missing"):
        load_catalog(dataset_copy)  # a shard lost since collection is damage, not a new dataset
    write_manifest(dataset_copy)  # what `collect` does: the folder now holds a smaller dataset
    assert load_catalog(tiny_dataset).fingerprint != load_catalog(dataset_copy).fingerprint
