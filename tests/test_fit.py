"""`vaimitate fit` end to end on a tiny real dataset: configs, resume, determinism, errors."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from typer.testing import CliRunner

from vaimitate.cli import CONFIGS, app
from vaimitate.config import FitConfig, from_dict, load, merge, read_yaml, to_dict
from vaimitate.learn.checkpoint import FitError, load_system
from vaimitate.learn.fit import fit

TINY = load(FitConfig, CONFIGS / "fit" / "tiny.yaml")
runner = CliRunner()


def tiny(path: Path, **kw: object) -> FitConfig:
    """A config from configs/fit/ shrunk to tiny sizes (the variant keys kept)."""
    data = merge(
        read_yaml(path),
        {k: getattr(TINY, k) for k in ("dim", "batch_size", "window", "val_fraction", "log_every")},
    )
    return dataclasses.replace(from_dict(FitConfig, data), **kw)


@pytest.mark.parametrize("path", sorted((CONFIGS / "fit").glob("*.yaml")), ids=lambda p: p.stem)
def test_fast_dev_run_of_every_fit_config(path: Path, tiny_dataset: Path, tmp_path: Path) -> None:
    run = fit(tiny_dataset, tiny(path), tmp_path, fast_dev_run=True, progress=False)
    assert (run / "config.yaml").exists()


def metrics(run: Path) -> list[dict[str, str]]:
    with open(run / "logs" / "version_0" / "metrics.csv") as fh:
        return [r for r in csv.DictReader(fh) if r.get("train/loss")]


def test_run_folder_holds_what_evaluation_needs(tiny_dataset: Path, tmp_path: Path) -> None:
    run = fit(
        tiny_dataset, dataclasses.replace(TINY, max_epochs=2), tmp_path, name="a", progress=False
    )
    summary = json.loads((run / "summary.json").read_text())
    assert summary["epochs"] == 2
    assert summary["stop_threshold"] == summary["stop_threshold"]  # calibrated: not NaN
    goal_use = summary["goal_use"]  # the figures that can tell goal use from copying
    assert len(goal_use["policy_acc_by_horizon"]) == TINY.window
    assert 0.0 <= goal_use["policy_acc_switch"] <= 1.0 and goal_use["switch_steps"] > 0
    assert "val/policy_acc_switch" in summary["metrics"]
    for name in ("last.ckpt", "best.ckpt"):
        system = load_system(run / "checkpoints" / name)
        assert system.data_fingerprint and system.env["config"]["camera"]["width"] == 84
        assert torch.isfinite(system.stop_threshold)
    last = torch.load(run / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    assert last["global_step"] == summary["global_steps"]  # the last epoch, not the best one
    rows = metrics(run)
    assert len(rows) >= 2 and all(float(r["train/loss"]) > 0 for r in rows)


def test_same_seed_same_curve_and_resume(tiny_dataset: Path, tmp_path: Path) -> None:
    cfg = dataclasses.replace(TINY, max_epochs=2)
    a = fit(tiny_dataset, cfg, tmp_path, name="a", progress=False)
    b = fit(tiny_dataset, cfg, tmp_path, name="b", progress=False)
    assert [r["train/loss"] for r in metrics(a)] == [r["train/loss"] for r in metrics(b)]
    c = fit(tiny_dataset, dataclasses.replace(cfg, seed=1), tmp_path, name="c", progress=False)
    assert [r["train/loss"] for r in metrics(a)] != [r["train/loss"] for r in metrics(c)]
    # resume the finished 2-epoch run of `a` for a third epoch
    more = dataclasses.replace(cfg, max_epochs=3)
    fit(tiny_dataset, more, tmp_path, resume=a / "checkpoints" / "last.ckpt", progress=False)
    assert json.loads((a / "summary.json").read_text())["epochs"] == 3
    assert (a / "logs" / "version_1" / "metrics.csv").exists()  # the first part is kept
    assert metrics(a) == metrics(b)


def test_resume_refuses_an_incompatible_checkpoint(tiny_dataset: Path, tmp_path: Path) -> None:
    ckpt = tmp_path / "x.ckpt"
    torch.save({"hyper_parameters": {"cfg": to_dict(TINY), "data_fingerprint": "x"}}, ckpt)
    with pytest.raises(FitError, match="different dataset"):
        fit(tiny_dataset, TINY, tmp_path, resume=ckpt, progress=False)
    torch.save(
        {"hyper_parameters": {"cfg": to_dict(dataclasses.replace(TINY, fusion="gated"))}}, ckpt
    )
    with pytest.raises(FitError, match="incompatible run: fusion='gated'"):
        fit(tiny_dataset, TINY, tmp_path, resume=ckpt, progress=False)
    ckpt.write_text("not a checkpoint")
    with pytest.raises(FitError, match="not a vaimitate checkpoint"):
        fit(tiny_dataset, TINY, tmp_path, resume=ckpt, progress=False)


def test_cli_fit_end_to_end(tiny_dataset: Path, tmp_path: Path) -> None:
    res = runner.invoke(
        app,
        [
            "fit",
            "--data",
            str(tiny_dataset),
            "--config",
            "tiny",
            "--fusion",
            "gated",
            "--loss",
            "triplet",
            "--max-epochs",
            "1",
            "--runs",
            str(tmp_path),
            "--name",
            "cli",
        ],
    )
    assert res.exit_code == 0, res.output
    cfg = (tmp_path / "cli" / "config.yaml").read_text()
    assert "fusion: gated" in cfg and "loss: triplet" in cfg
    assert (tmp_path / "cli" / "checkpoints" / "last.ckpt").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--data", "nowhere"], "does not exist"),
        (["--fusion", "sum"], "unknown fusion 'sum' (valid: concat, gated)"),
        (["--model", "vae"], "unknown model 'vae'"),
        (["--loss", "l1"], "unknown loss 'l1'"),
        (["--set", "lrate=3"], "unknown config key 'lrate'"),
        (["--set", "window=400"], "too small for one batch"),
        (["--config", "nonexistent"], "config 'nonexistent' not found"),
        (["--resume", "missing.ckpt"], "checkpoint missing.ckpt does not exist"),
    ],
)
def test_cli_fit_bad_input(
    tiny_dataset: Path, tmp_path: Path, args: list[str], message: str
) -> None:
    if "--data" not in args:
        args = ["--data", str(tiny_dataset), *args]
    res = runner.invoke(
        app,
        ["fit", "--config", "tiny", "--runs", str(tmp_path), *args]
        if "--config" not in args
        else ["fit", "--runs", str(tmp_path), *args],
    )
    assert res.exit_code == 2, res.output
    assert message in res.output and "Traceback" not in res.output


@pytest.mark.slow
@pytest.mark.parametrize("state", ["reset", "carry"])
def test_two_process_ddp_fit_on_cpu(tiny_dataset: Path, tmp_path: Path, state: str) -> None:
    """carry: each rank runs its own lanes (data/lanes.py), all of the same length."""
    env = {**os.environ, "CUDA_VISIBLE_DEVICES": ""}
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "vaimitate",
            "fit",
            "--data",
            str(tiny_dataset),
            "--config",
            "tiny",
            "--max-epochs",
            "1",
            "--devices",
            "2",
            "--set",
            "batch_size=2",
            "--set",
            f"policy_state={state}",
            "--runs",
            str(tmp_path),
            "--name",
            "ddp",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads((tmp_path / "ddp" / "summary.json").read_text())
    assert summary["epochs"] == 1 and summary["global_steps"] >= 1
