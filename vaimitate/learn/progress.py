"""What a fit prints: a live bar on a terminal, one line per epoch anywhere else, no chatter.

A log file, CI or nohup gets no carriage-return redraws (tqdm writes thousands of characters an
epoch there) but one line when an epoch ends, after its validation::

    epoch 3/10  train/loss 3.084  val/loss 3.101  val/inverse_acc 0.612  ...  26.1 s

The reach stage's parts have one long epoch each: there, a line every N steps::

    reach encoder  step 300/6000  loss 0.912  41.3 steps/s  ETA 2 min 18 s

Lightning's tips and the warnings of libraries we cannot fix are dropped by exact message, so a
new warning still shows. pyproject.toml's pytest ``filterwarnings`` lists the same messages.
"""

from __future__ import annotations

import logging
import sys
import time
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import lightning as L
from lightning.pytorch.callbacks import TQDMProgressBar
from lightning.pytorch.utilities.warnings import PossibleUserWarning

LINE_METRICS = ("train/loss", "val/loss", "val/inverse_acc", "val/policy_acc")
"""the figures of the epoch line, those a run logs (the Inverse baseline has no policy_acc)"""

THIRD_PARTY_WARNINGS: tuple[tuple[str, type[Warning]], ...] = (
    # lightning/pytorch/utilities/_pytree.py still builds torch's deprecated LeafSpec
    (
        r"`isinstance\(treespec, LeafSpec\)` is deprecated, use `isinstance\(treespec, "
        r"TreeSpec\) and treespec\.is_leaf\(\)` instead\.$",
        FutureWarning,
    ),
    # num_workers=0 is our measured choice with frames in RAM (FitConfig.num_workers); Lightning
    # suggests cpu_count - 1 workers whatever the data, on machines with more than 2 cores
    (
        r"The '(train|val)_dataloader' does not have many workers which may be a bottleneck\. "
        r"Consider increasing the value of the `num_workers` argument` to `num_workers=\d+` in "
        r"the `DataLoader` to improve performance\.$",
        PossibleUserWarning,
    ),
    # policy_state=carry's lanes (data/lanes.py) are an IterableDataset of whole batches whose
    # workers each take their own batches, so its __len__ is exact; Lightning warns of any
    (
        r"Your `IterableDataset` has `__len__` defined\. In combination with multi-process data "
        r"loading \(when num_workers > 1\), `__len__` could be inaccurate if each worker is not "
        r"configured independently to avoid having duplicate data\.$",
        UserWarning,
    ),
)

CHATTER = ("💡 Tip:", "TPU available:")
"""Lightning's info lines that no Trainer argument switches off: an advert and a TPU count"""


class _DropChatter(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith(CHATTER)


@contextmanager
def quiet(messages: Sequence[str] = ()) -> Iterator[None]:
    """Within the block: no third-party warnings of THIRD_PARTY_WARNINGS, no Lightning chatter.

    messages: more anchored message regexes to ignore (a warning that is wrong for this fit).
    Scoped, so a caller's own warning filters are as they were afterwards.
    """
    # the records are made by this logger itself, so a filter on it sees every one
    rank_zero = logging.getLogger("lightning.pytorch.utilities.rank_zero")
    chatter = _DropChatter()
    rank_zero.addFilter(chatter)
    try:
        with warnings.catch_warnings():
            for message, category in THIRD_PARTY_WARNINGS:
                warnings.filterwarnings("ignore", message, category)
            for message in messages:
                warnings.filterwarnings("ignore", message)
            yield
    finally:
        rank_zero.removeFilter(chatter)


def epoch_line(epoch: int, epochs: int, metrics: dict[str, float], seconds: float) -> str:
    """``epoch 3/10  train/loss 3.084  ...  26.1 s`` (epoch counted from 1)."""
    parts = [f"epoch {epoch}/{epochs}"]
    parts += [f"{k} {float(metrics[k]):.3f}" for k in LINE_METRICS if k in metrics]
    parts.append(f"{seconds:.1f} s")
    return "  ".join(parts)


class EpochLine(L.Callback):
    """Prints one epoch_line on stdout (rank zero) when an epoch and its validation end."""

    def __init__(self) -> None:
        self.start = time.perf_counter()

    def on_train_epoch_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.start = time.perf_counter()

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        # validation at the epoch's end has run by now: callback_metrics hold its figures
        if not trainer.is_global_zero:
            return
        metrics = {k: float(v) for k, v in trainer.callback_metrics.items()}
        line = epoch_line(
            trainer.current_epoch + 1,
            trainer.max_epochs or 0,
            metrics,
            time.perf_counter() - self.start,
        )
        print(line, file=sys.stdout, flush=True)  # sys.stdout now: a CliRunner swaps it


def _duration(seconds: float) -> str:
    """``7 s``, ``2 min 18 s``, ``1 h 04 min``."""
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


def step_line(name: str, step: int, steps: int, loss: float, rate: float) -> str:
    """``reach encoder  step 300/6000  loss 0.912  41.3 steps/s  ETA 2 min 18 s``."""
    eta = _duration((steps - step) / rate) if rate > 0 else "?"
    return f"{name}  step {step}/{steps}  loss {loss:.3f}  {rate:.1f} steps/s  ETA {eta}"


class StepLine(L.Callback):
    """Prints one step_line on stdout (rank zero) every ``every`` steps and at the last one;
    the rate counts the steps since this (re)start."""

    def __init__(self, name: str, every: int) -> None:
        self.name, self.every = name, max(1, every)
        self.start, self.first = time.perf_counter(), 0

    def on_train_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.start, self.first = time.perf_counter(), trainer.global_step

    def on_train_batch_end(
        self, trainer: L.Trainer, pl_module: L.LightningModule, outputs: Any, batch: Any, i: int
    ) -> None:
        step, steps = trainer.global_step, trainer.max_steps
        if not trainer.is_global_zero or (step % self.every and step != steps):
            return
        loss = outputs["loss"] if isinstance(outputs, dict) else outputs
        rate = (step - self.first) / max(time.perf_counter() - self.start, 1e-9)
        line = step_line(self.name, step, steps, float(loss), rate)
        print(line, file=sys.stdout, flush=True)  # sys.stdout now: a CliRunner swaps it


def progress_callbacks(
    refresh_rate: int, tty: bool | None = None, steps: tuple[str, int] | None = None
) -> list[L.Callback]:
    """The live bar where stdout is a terminal (redrawn every refresh_rate steps), else lines:
    one per epoch, or, ``steps`` = (name, N), a ``StepLine`` every N steps."""
    if sys.stdout.isatty() if tty is None else tty:
        return [TQDMProgressBar(refresh_rate=refresh_rate)]
    return [StepLine(*steps) if steps else EpochLine()]
