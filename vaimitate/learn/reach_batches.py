"""The reach stage's batches: pairs drawn from the frames (or features) held in memory.

Batch k of a part is drawn by a generator of its own, seeded by (seed, part, rank, k)
(``StepBatches``): a fit resumed at step k draws what an unbroken fit draws from there, whatever
Lightning prefetched before the interruption, and each DDP rank draws its own pairs. The
batches are whole (no collation): Lightning moves their tensors to the device.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import NamedTuple

import lightning as L
import numpy as np
import torch
from torch import Tensor

from vaimitate.config import ReachConfig
from vaimitate.learn.reach import Frames, controller_pairs, reach_pairs

ENCODER_TAG, HEADS_TAG = 0x91C, 0x2EAC
"""the parts' seeds: the pixel encoder's and the heads' pairs never coincide"""


class FramePairs(NamedTuple):
    """The pixel encoder's batch of B labelled pairs of frames."""

    frames: Tensor
    """(2B, 42, 42) uint8 (or, reach.encoder=rgb, (2B, 84, 84, 3)): pair b is rows 2b, 2b+1"""
    bins: Tensor
    """(B,) int64 gap bin 0..3"""
    weight: Tensor
    """(B,) float32 loss weight"""


class FeaturePairs(NamedTuple):
    """The heads' batch: B labelled pairs of unit features and M controller pairs."""

    u_i: Tensor
    """(B, D) float32 the first view's unit features"""
    u_j: Tensor
    """(B, D) float32 the second view's"""
    bins: Tensor
    """(B,) int64 gap bin 0..3"""
    weight: Tensor
    """(B,) float32 loss weight"""
    c_i: Tensor
    """(M, D) float32 the controller pairs' first views"""
    c_j: Tensor
    """(M, D) float32 ... and the views 1..controller_gap ahead"""
    action: Tensor
    """(M,) int64 the first movement action from c_i toward c_j"""


def draw_frame_pairs(
    frames: np.ndarray, pool: Frames, cfg: ReachConfig, rng: np.random.Generator
) -> FramePairs:
    """frames: (F, 42, 42) uint8 (or (F, 84, 84, 3)) -> one batch of reach.encoder_batch pairs."""
    pairs, bins, weight = reach_pairs(pool, cfg.encoder_batch, cfg, rng)
    both = torch.from_numpy(frames[pairs.reshape(-1)])  # (2B, ...): one pass for both views
    return FramePairs(both, torch.from_numpy(bins), torch.from_numpy(weight))


def draw_feature_pairs(
    u: np.ndarray, action: np.ndarray, pool: Frames, cfg: ReachConfig, rng: np.random.Generator
) -> FeaturePairs:
    """u: (F, D) float32 unit features, action: (F,) the recorded actions -> one batch of
    reach.batch_size reach pairs and as many controller pairs (fewer: no-op-only pairs drop).
    The rows are gathered in numpy: torch's index kernel is ~20x slower on a busy CPU."""
    pairs, bins, weight = reach_pairs(pool, cfg.batch_size, cfg, rng)
    cpairs, label = controller_pairs(pool, action, cfg.batch_size, cfg, rng)
    rows = [torch.from_numpy(u[p]) for p in (pairs[:, 0], pairs[:, 1], cpairs[:, 0], cpairs[:, 1])]
    return FeaturePairs(
        rows[0],
        rows[1],
        torch.from_numpy(bins),
        torch.from_numpy(weight),
        rows[2],
        rows[3],
        torch.from_numpy(label),
    )


Draw = Callable[[np.random.Generator], NamedTuple]


class StepBatches:
    """Batches start..steps-1 of a part, batch k from its own seeded generator.

    ``len`` is all ``steps``: Lightning counts a resumed epoch's batches from where it stopped.
    Resumable for Lightning (``state_dict``): the stream is the seed's, its place the trainer's
    step, so the state only checks that a resume draws from the same stream.
    """

    def __init__(self, draw: Draw, steps: int, seed: int, tag: int, rank: int = 0, start: int = 0):
        """draw: a generator -> one batch; tag: the part's (``ENCODER_TAG``, ``HEADS_TAG``)."""
        self.draw, self.steps, self.seed, self.tag = draw, steps, seed, tag
        self.rank, self.start = rank, start

    def __len__(self) -> int:
        return self.steps

    def __iter__(self) -> Iterator[NamedTuple]:
        for k in range(self.start, self.steps):
            yield self.draw(np.random.default_rng([self.seed, self.tag, self.rank, k]))

    def state_dict(self) -> dict[str, int]:
        return {"seed": self.seed, "tag": self.tag, "steps": self.steps}

    def load_state_dict(self, state: dict[str, int]) -> None:
        if state != self.state_dict():
            raise ValueError(f"a resume of other batches: {state} (now {self.state_dict()})")


class PairData(L.LightningDataModule):
    """A part's training batches, from the step its Trainer starts at (0, or a resume's)."""

    def __init__(self, draw: Draw, steps: int, seed: int, tag: int) -> None:
        super().__init__()
        self.draw, self.steps, self.seed, self.tag = draw, steps, seed, tag

    def train_dataloader(self) -> StepBatches:
        # called after a resume restored the loops: global_step is the steps already trained
        trainer = self.trainer
        if trainer is None:
            raise RuntimeError("PairData.train_dataloader runs under a Trainer")
        rank, start = trainer.global_rank, trainer.global_step
        return StepBatches(self.draw, self.steps, self.seed, self.tag, rank, start)
