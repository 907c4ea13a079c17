"""Goal-relabelled training windows: a LightningDataModule over the exploration shards.

A window is T consecutive transitions inside one segment (frames s_0..s_T, actions a_0..a_{T-1})
and its goal is the window's last frame s_T: the paper changes the goal every 20 frames. Each
training epoch cuts every segment into non-overlapping windows from a random offset (seeded by
(seed, epoch)), so an epoch sees each transition about once and successive epochs see different
window boundaries. Validation uses offset 0, always the same windows.
"""

from __future__ import annotations

import logging
from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from vaimitate.config import FitConfig
from vaimitate.data.batch import Window
from vaimitate.data.frames import (
    FRAME_BYTES,
    Catalog,
    DiskFrames,
    MemoryFrames,
    available_ram,
    load_catalog,
)
from vaimitate.data.lanes import POLICY_STATES, LaneBatches, lanes
from vaimitate.data.validate import DatasetError

log = logging.getLogger(__name__)
IN_MEMORY = ("auto", "always", "never")


def segment_spans(cat: Catalog) -> np.ndarray:
    """(G, 2) [first frame, number of transitions] of every segment."""
    starts = np.flatnonzero(np.r_[True, np.diff(cat.segment) != 0])
    ends = np.r_[starts[1:], len(cat.segment)]
    return np.stack([starts, ends - starts - 1], axis=1)


def split_segments(n_segments: int, val_fraction: float, seed: int) -> tuple[np.ndarray, ...]:
    """(train, val) segment numbers: a seeded permutation, never a window-level split."""
    order = np.random.default_rng([seed, 0x5EED]).permutation(n_segments)
    n_val = int(round(n_segments * val_fraction))
    if val_fraction > 0:
        n_val = min(max(n_val, 1), n_segments - 1)
    return np.sort(order[n_val:]), np.sort(order[:n_val])


def goal_frames(
    starts: np.ndarray, spans: np.ndarray, T: int, K: int, rng: np.random.Generator
) -> np.ndarray:
    """(W,) the goal frame of each window: starts + h, h ~ U[T, K] cut at the segment's end.

    K <= T gives the window's last frame (h = T), the paper's goal. Step t of a window then sees
    a goal h − t steps away, so horizons reach K where the segment is long enough.
    """
    ends = spans[:, 0] + spans[:, 1]  # last frame of each segment
    seg = np.searchsorted(spans[:, 0], starts, side="right") - 1
    room = ends[seg] - starts  # h may not pass the segment's last frame
    top = np.minimum(max(K, T), room)
    return starts + rng.integers(T, top + 1)


def window_starts(spans: np.ndarray, T: int, rng: np.random.Generator | None) -> np.ndarray:
    """First frames of non-overlapping T-step windows in each span (random offset if rng)."""
    out = []
    for first, n in spans:
        if n < T:
            continue
        off = int(rng.integers(0, min(T, n - T + 1))) if rng is not None else 0
        out.append(first + np.arange(off, n - T + 1, T))
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def fewest_windows(spans: np.ndarray, T: int) -> int:
    """The fewest windows ``window_starts`` can give with a random offset (the worst offset in
    every span): the training epoch's size when the offsets are unlucky."""
    n = spans[:, 1][spans[:, 1] >= T]
    worst = np.minimum(T, n - T + 1) - 1
    return int(((n - T - worst) // T + 1).sum())


class WindowDataset(Dataset):
    """Windows at given start frames; items are unbatched ``Window`` tuples."""

    def __init__(
        self,
        cat: Catalog,
        frames: MemoryFrames | DiskFrames,
        starts: np.ndarray,
        T: int,
        goals: np.ndarray | None = None,
    ):
        """goals: (W,) goal frame per window; None = each window's last frame."""
        self.frames, self.starts, self.T, self.goals = frames, starts, T, goals
        self.action, self.segment, self.pose = cat.action, cat.segment, cat.pose

    def __len__(self) -> int:
        return len(self.starts)

    def __getitem__(self, i: int) -> Window:
        lo = int(self.starts[i])
        hi = lo + self.T + 1
        obs = torch.from_numpy(np.ascontiguousarray(self.frames.get(lo, hi)))[:, None]
        act = torch.from_numpy(self.action[lo : hi - 1].copy())
        prev = torch.empty_like(act)
        prev[1:] = act[:-1]
        # the action before the window counts only if it belongs to the same segment
        same = lo > 0 and self.segment[lo - 1] == self.segment[lo]
        prev[0] = int(self.action[lo - 1]) if same else -1
        pose = torch.from_numpy(self.pose[lo:hi].copy())
        if self.goals is None or int(self.goals[i]) == hi - 1:
            goal = obs[-1].clone()
        else:
            g = int(self.goals[i])
            goal = torch.from_numpy(np.ascontiguousarray(self.frames.get(g, g + 1)))  # (1, 42, 42)
        # cont: a window alone starts the policy from a zero state (data/lanes.py sets it)
        return Window(obs, act, prev, goal, pose, cont=torch.tensor(False))


class WindowDataModule(L.LightningDataModule):
    """Train/val windows of the dataset in ``folder`` for a ``FitConfig``."""

    def __init__(self, folder: Path, cfg: FitConfig):
        super().__init__()
        if cfg.in_memory not in IN_MEMORY:
            raise ValueError(f"unknown in_memory '{cfg.in_memory}' (valid: {', '.join(IN_MEMORY)})")
        if cfg.window < 1:
            raise ValueError(f"window must be at least 1, got {cfg.window}")
        if cfg.goal_horizon < 0 or 0 < cfg.goal_horizon < cfg.window:
            raise ValueError(
                f"goal_horizon must be 0 (the window's last frame) or at least window "
                f"({cfg.window}), got {cfg.goal_horizon}"
            )
        if cfg.policy_state not in POLICY_STATES:
            valid = ", ".join(sorted(POLICY_STATES))
            raise ValueError(f"unknown policy_state '{cfg.policy_state}' (valid: {valid})")
        if cfg.goal != "last":
            raise ValueError(f"unknown goal '{cfg.goal}' (valid: last)")
        self.folder, self.cfg = Path(folder), cfg
        self.cat = load_catalog(self.folder)  # cheap: small arrays only; raises on a bad folder
        spans = segment_spans(self.cat)
        self.train_seg, self.val_seg = split_segments(len(spans), cfg.val_fraction, cfg.seed)
        self.train_spans, self.val_spans = spans[self.train_seg], spans[self.val_seg]
        T, B = cfg.window, cfg.batch_size
        # the worst random offset, not offset 0: an epoch with fewer windows than a batch has
        # no batch at all (drop_last), and Lightning then trains nothing and saves nothing
        if fewest_windows(self.train_spans, T) < B:
            raise DatasetError(
                f"{self.folder}: too small for one batch of {B} windows of {T} steps in the "
                f"training split (longest segment: {int(spans[:, 1].max())} transitions)"
            )
        if cfg.val_fraction > 0 and len(window_starts(self.val_spans, T, None)) == 0:
            raise DatasetError(
                f"{self.folder}: no {T}-step window in the validation segments; "
                "collect more steps or lower `window`"
            )
        self.frames: MemoryFrames | DiskFrames | None = None

    @property
    def frames_bytes(self) -> int:
        return int(self.cat.offsets[-1]) * FRAME_BYTES

    def use_memory(self) -> bool:
        if self.cfg.in_memory == "auto":
            return self.frames_bytes < 0.5 * available_ram()
        return self.cfg.in_memory == "always"

    def setup(self, stage: str | None = None) -> None:
        if self.frames is not None:
            return
        if self.use_memory():
            log.info(
                "holding %d greyscale frames in RAM: %.0f MB",
                self.cat.offsets[-1],
                self.frames_bytes / 1e6,
            )
            self.frames = MemoryFrames(self.cat, self.folder / ".cache")
        else:
            log.info(
                "reading frames from the shards per window (%.0f MB would not fit in RAM)",
                self.frames_bytes / 1e6,
            )
            self.frames = DiskFrames(self.cat)

    def _loader(
        self, starts: np.ndarray, shuffle: bool, seed: int, goals: np.ndarray | None = None
    ) -> DataLoader:
        assert self.frames is not None, "call setup() first"
        ds = WindowDataset(self.cat, self.frames, starts, self.cfg.window, goals)
        n = self.cfg.num_workers
        return DataLoader(
            ds,
            batch_size=self.cfg.batch_size,
            shuffle=shuffle,
            drop_last=shuffle,
            num_workers=n,
            persistent_workers=False,
            generator=torch.Generator().manual_seed(seed) if shuffle else None,
        )

    def train_dataloader(self) -> DataLoader:
        # rebuilt every epoch (Trainer(reload_dataloaders_every_n_epochs=1)): new offsets
        epoch = self.trainer.current_epoch if self.trainer is not None else 0
        rng = np.random.default_rng([self.cfg.seed, epoch])
        starts = window_starts(self.train_spans, self.cfg.window, rng)
        goals = None
        if self.cfg.goal_horizon > 0:
            goals = goal_frames(
                starts, self.train_spans, self.cfg.window, self.cfg.goal_horizon, rng
            )
        if self.cfg.policy_state == "carry":
            return self._lanes(starts, goals, rng)
        return self._loader(starts, shuffle=True, seed=self.cfg.seed * 100_003 + epoch, goals=goals)

    def _lanes(
        self, starts: np.ndarray, goals: np.ndarray | None, rng: np.random.Generator
    ) -> DataLoader:
        """policy_state=carry: this rank's B lanes of the B × world_size (data/lanes.py)."""
        assert self.frames is not None, "call setup() first"
        rank, world = 0, 1
        if self.trainer is not None:
            rank, world = self.trainer.global_rank, self.trainer.world_size
        B = self.cfg.batch_size
        index, cont = lanes(starts, self.cfg.window, B * world, rng)
        if len(index) == 0:
            raise DatasetError(
                f"{self.folder}: {len(starts)} training windows of {self.cfg.window} steps, too "
                f"few for {B * world} lanes (policy_state=carry: batch_size × devices)"
            )
        mine = slice(rank * B, (rank + 1) * B)
        ds = WindowDataset(self.cat, self.frames, starts, self.cfg.window, goals)
        batches = LaneBatches(ds, index[:, mine], cont[:, mine])
        return DataLoader(batches, batch_size=None, num_workers=self.cfg.num_workers)

    # Validation keeps the paper's goal (the window's last frame) whatever goal_horizon is, so
    # every config is measured on the same pairs and the by-horizon accuracy is comparable.

    def val_dataloader(self) -> DataLoader:
        return self._loader(window_starts(self.val_spans, self.cfg.window, None), False, 0)
