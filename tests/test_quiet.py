"""What `vaimitate fit` prints into a log: one line per epoch, no bars, tips or warnings."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from lightning.pytorch.callbacks import TQDMProgressBar

from vaimitate.learn.progress import EpochLine, epoch_line, progress_callbacks

# the only other lines a fit may print: the device, why it stopped, a resume, the run folder;
# the reach stage's parts print a line every few steps and the stage its summary line
# (learn/progress.py StepLine, learn/reach_run.py)
EXPECTED = (
    "GPU available:",
    "`Trainer.fit` stopped:",
    "Restor",
    "reach encoder  step ",
    "reach heads  step ",
    "reach stage:",
    "run folder:",
)


def test_epoch_line_format() -> None:
    metrics = {"train/loss": 1.23456, "val/policy_acc": 0.75, "val/forward": 0.1}
    line = epoch_line(3, 10, metrics, 26.04)
    assert line == "epoch 3/10  train/loss 1.235  val/policy_acc 0.750  26.0 s"


def test_bar_on_a_terminal_lines_elsewhere() -> None:
    assert isinstance(progress_callbacks(5, tty=True)[0], TQDMProgressBar)
    assert isinstance(progress_callbacks(5, tty=False)[0], EpochLine)
    assert isinstance(progress_callbacks(5)[0], EpochLine)  # pytest's stdout is no terminal


def fit_output(args: list[str]) -> str:
    """stdout and stderr of a real `vaimitate fit`, its stdout a pipe as in CI or nohup."""
    proc = subprocess.run(
        [sys.executable, "-m", "vaimitate", "fit", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout
    return proc.stdout


def check_quiet(out: str, epochs: list[str]) -> None:
    assert "\r" not in out  # no progress-bar redraws
    for noise in ("Tip", "limit_train_batches", "limit_val_batches", "Warning", "warn"):
        assert noise not in out, out
    lines = [ln for ln in out.splitlines() if ln.startswith("epoch ")]
    assert [ln.split()[1] for ln in lines] == epochs, out
    for ln in lines:
        assert "train/loss" in ln and "val/policy_acc" in ln and ln.endswith(" s"), ln
    others = [ln for ln in out.splitlines() if ln and ln not in lines]
    assert all(ln.startswith(EXPECTED) for ln in others), others


@pytest.mark.slow
def test_fit_into_a_log_is_one_line_per_epoch(tiny_dataset: Path, tmp_path: Path) -> None:
    # log_every=10 > the tiny data's 1 batch an epoch: Lightning would warn about that
    common = ["--data", str(tiny_dataset), "--config", "tiny", "--set", "log_every=10"]
    out = fit_output([*common, "--max-epochs", "2", "--runs", str(tmp_path), "--name", "q"])
    check_quiet(out, ["1/2", "2/2"])
    # a resume writes into its non-empty checkpoints/ folder: no warning about it either
    last = tmp_path / "q" / "checkpoints" / "last.ckpt"
    out = fit_output([*common, "--max-epochs", "3", "--resume", str(last)])
    check_quiet(out, ["3/3"])
