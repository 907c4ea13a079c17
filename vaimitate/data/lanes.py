"""Lanes of windows for ``policy_state=carry``: truncated back-propagation through time.

With ``policy_state=reset`` (the default) every training window starts the policy's LSTM from
a zero state, so it never runs more than T steps, while a trial runs it for 150 (issue 8). With
``carry`` the batches are cut into B lanes instead: the b-th window of batch k+1 is the window
that follows the b-th window of batch k in the same segment, where there is one, and the system
carries the LSTM state from one to the next (detached: gradients stay inside a window). A lane
is a chain of segments, each cut into its consecutive windows in order; ``cont`` says where a
window continues the one before it in its lane (False at each segment's first window: the
state is zeroed there).

Under DDP each rank takes its own B of the B × world_size lanes, all cut to the same length,
so every rank runs the same number of batches. The lanes come as an ``IterableDataset`` of
whole batches: Lightning injects no sampler into one, so nothing can reorder them.
"""

from __future__ import annotations

import numpy as np
import torch
from torch.utils.data import IterableDataset, default_collate, get_worker_info

from vaimitate.data.batch import Window

POLICY_STATES = ("reset", "carry")
"""FitConfig.policy_state: every window from a zero LSTM state, or carried along lanes"""


def lanes(
    starts: np.ndarray, T: int, n: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """starts: (W,) first frames of non-overlapping T-step windows, each segment's in order
    (``window_starts``) -> (L, n) int64 window indices (row k: batch k, column b: lane b) and
    (L, n) bool: the window continues the one in the row above (the next window of its
    segment). The runs of consecutive windows (one segment's each) are laid end to end in a
    seeded order and cut into n lanes of L = W // n windows: a run cut at a lane's end goes on
    at the next lane's start, from a zero state there."""
    rows = len(starts) // n
    if rows == 0:
        return np.zeros((0, n), np.int64), np.zeros((0, n), bool)
    # consecutive windows of one segment are exactly T frames apart; two segments never are
    # (a window ends on its segment's frames, the next segment starts after them)
    new_run = np.r_[True, np.diff(starts) != T]
    runs = np.split(np.arange(len(starts)), np.flatnonzero(new_run)[1:])
    order = np.concatenate([runs[r] for r in rng.permutation(len(runs))])
    index = order[: rows * n].reshape(n, rows).T  # lane b: order[b*L : (b+1)*L]
    cont = np.zeros((rows, n), bool)
    cont[1:] = starts[index[1:]] == starts[index[:-1]] + T
    return index, cont


class LaneBatches(IterableDataset):
    """Whole batches of a map-style window dataset, lane by lane (``lanes``), with ``cont``.

    index, cont: (L, B) this rank's lanes. With DataLoader workers, worker w yields batches
    w, w + workers, ...; the DataLoader takes them round-robin, so the order is kept."""

    def __init__(self, dataset, index: np.ndarray, cont: np.ndarray):
        self.dataset, self.index, self.cont = dataset, index, cont

    def __len__(self) -> int:
        return len(self.index)

    def __iter__(self):
        info = get_worker_info()
        lo, step = (0, 1) if info is None else (info.id, info.num_workers)
        for k in range(lo, len(self.index), step):
            batch: Window = default_collate([self.dataset[int(i)] for i in self.index[k]])
            yield batch._replace(cont=torch.from_numpy(self.cont[k].copy()))
