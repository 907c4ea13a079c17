"""The reach stage under Lightning: determinism, a resume in the middle of either part, its
lines in a log, and the retired settings (reach.labels, near_m, near_deg, beside)."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path
from typing import Any

import lightning as L
import pytest
import torch
from typer.testing import CliRunner

from tests.test_quiet import EXPECTED, fit_output
from vaimitate.cli import app
from vaimitate.config import FitConfig, ReachConfig, load
from vaimitate.learn.checkpoint import FitError, load_system
from vaimitate.learn.fit import fit
from vaimitate.learn.reach_stage import RETIRED
from vaimitate.learn.reach_trainer import part_checkpoint

CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "fit"
SMALL = {"encoder_steps": 12, "steps": 12}
"""12 steps a part: a checkpoint every 2 (learn/reach_trainer.py CHECKPOINTS)"""
runner = CliRunner()


def small(**reach: object) -> FitConfig:
    base = load(FitConfig, CONFIGS / "tiny.yaml", ["max_epochs=1"])
    return dataclasses.replace(base, reach=dataclasses.replace(base.reach, **{**SMALL, **reach}))


def copy_run(run: Path, where: Path) -> Path:
    """A private copy of a run folder -> its last.ckpt."""
    shutil.copytree(run, where)
    return where / "checkpoints" / "last.ckpt"


def stage_only(data: Path, ckpt: Path, cfg: FitConfig, **kw: object) -> Path:
    return fit(data, cfg, resume=ckpt, stage="reach", progress=False, **kw)


def saved(ckpt: Path) -> tuple[dict[str, torch.Tensor], dict]:
    """The heads' state_dict and report a checkpoint carries (the report without its time)."""
    blob = torch.load(ckpt, map_location="cpu", weights_only=False)["reach"]
    return blob["state_dict"], {k: v for k, v in blob["report"].items() if k != "seconds"}


def same_heads(a: Path, b: Path) -> None:
    (sa, ra), (sb, rb) = saved(a), saved(b)
    assert sa.keys() == sb.keys()
    assert all(torch.equal(sa[k], sb[k]) for k in sa), [
        k for k in sa if not torch.equal(sa[k], sb[k])
    ]
    assert ra == rb


@pytest.fixture(scope="module")
def main_run(tiny_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A one-epoch tiny main fit without its reach stage (read-only: copy it)."""
    runs = tmp_path_factory.mktemp("reach-main")
    return fit(tiny_dataset, small(), runs, name="main", progress=False, stage="main")


@pytest.fixture(scope="module")
def unbroken(main_run: Path, tiny_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """last.ckpt of main_run with the heads of an uninterrupted reach stage."""
    ckpt = copy_run(main_run, tmp_path_factory.mktemp("unbroken") / "run")
    stage_only(tiny_dataset, ckpt, small())
    return ckpt


class Interrupted(Exception):
    pass


class Interrupt(L.Callback):
    """Raises after step ``step`` of the reach part ``part`` (a crash, a Ctrl-C, a lost node)."""

    def __init__(self, part: str, step: int) -> None:
        self.part, self.step = part, step

    def on_train_batch_end(
        self, trainer: L.Trainer, pl_module: L.LightningModule, outputs: Any, batch: Any, i: int
    ) -> None:
        if pl_module.hparams.get("part") == self.part and trainer.global_step == self.step:
            raise Interrupted


def test_the_same_seed_gives_the_same_heads(
    main_run: Path, unbroken: Path, tiny_dataset: Path, tmp_path: Path
) -> None:
    ckpt = copy_run(main_run, tmp_path / "again")
    stage_only(tiny_dataset, ckpt, small())
    same_heads(ckpt, unbroken)
    system = load_system(ckpt)  # what the nav agent reads
    assert system.reach_heads.encoder is not None and system.reach_heads.reach is not None


@pytest.mark.parametrize("part", ["encoder", "heads"])
def test_a_resume_in_the_middle_of_a_part_ends_as_an_unbroken_stage(
    main_run: Path,
    unbroken: Path,
    tiny_dataset: Path,
    tmp_path: Path,
    part: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    ckpt = copy_run(main_run, tmp_path / "run")
    with pytest.raises(Interrupted):  # at step 5: the part's last checkpoint is step 4's
        stage_only(tiny_dataset, ckpt, small(), callbacks=[Interrupt(part, 5)])
    assert "reach" not in torch.load(ckpt, map_location="cpu", weights_only=False)
    at = part_checkpoint(tmp_path / "run", part)
    assert torch.load(at, map_location="cpu", weights_only=False)["global_step"] == 4
    said = f"reach {part} stopped at step 5: `vaimitate fit --resume {at}` goes on from step 4"
    assert said in capsys.readouterr().err
    # a resume of the part's checkpoint: the stage goes on from step 4 and saves the heads
    if part == "encoder":  # a bare `fit --resume`: the part's own settings
        res = runner.invoke(app, ["fit", "--data", str(tiny_dataset), "--resume", str(at)])
        assert res.exit_code == 0 and str((tmp_path / "run").resolve()) in res.output, res.output
    else:
        run = fit(tiny_dataset, small(), resume=at, progress=False)
        assert run == (tmp_path / "run").resolve()
    same_heads(ckpt, unbroken)
    with pytest.raises(FitError, match="reach.steps=12 \\(now 13\\)"):  # its own settings only
        fit(tiny_dataset, small(steps=13), resume=at, progress=False)
    with pytest.raises(FitError, match="reach stage checkpoint"):
        fit(tiny_dataset, small(), resume=at, progress=False, stage="main")


@pytest.mark.slow
def test_the_reach_stage_prints_a_line_every_few_steps_into_a_log(
    main_run: Path, tiny_dataset: Path, tmp_path: Path
) -> None:
    ckpt = copy_run(main_run, tmp_path / "run")
    args = ["--data", str(tiny_dataset), "--stage", "reach", "--resume", str(ckpt)]
    args += ["--config", "tiny", "--set", "reach.encoder_steps=12", "--set", "reach.steps=12"]
    out = fit_output(args)
    assert "\r" not in out and "warn" not in out.lower(), out
    for part in ("encoder", "heads"):
        lines = [ln for ln in out.splitlines() if ln.startswith(f"reach {part}  step ")]
        assert [ln.split()[3] for ln in lines] == [f"{k}/12" for k in range(1, 13)], out
        assert all(" loss " in ln and " steps/s  ETA " in ln for ln in lines), lines
    assert all(ln.startswith(EXPECTED) for ln in out.splitlines() if ln), out


@pytest.mark.parametrize("key", RETIRED)
def test_a_retired_reach_setting_is_refused_in_one_line(tiny_dataset: Path, key: str) -> None:
    res = runner.invoke(app, ["fit", "--data", str(tiny_dataset), "--set", f"reach.{key}=1"])
    assert res.exit_code != 0 and res.output.count("\n") == 1, res.output
    assert f"unknown config key 'reach.{key}' (valid: " in res.output
    assert "encoder_steps" in res.output  # the valid keys are listed
    assert len(dataclasses.fields(ReachConfig)) <= 15


def test_a_checkpoint_with_the_retired_settings_loads_the_same_heads(
    unbroken: Path, tiny_dataset: Path, tmp_path: Path
) -> None:
    """A checkpoint written before the settings were retired (their defaults stored in the fit's
    config and with the heads) loads, with the same heads, and takes a new reach stage."""
    old = copy_run(unbroken.parents[1], tmp_path / "old")
    blob = torch.load(old, map_location="cpu", weights_only=False)
    retired = {"labels": "gaps", "near_m": 0.3, "near_deg": 30.0, "beside": 0.0}
    blob["hyper_parameters"]["cfg"]["reach"].update(retired)
    blob["reach"]["cfg"].update(retired)
    torch.save(blob, old)
    heads, new = load_system(old).reach_heads, load_system(unbroken).reach_heads
    a, b = heads.state_dict(), new.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    stage_only(tiny_dataset, old, small(encoder="features"))
    assert load_system(old).reach_heads.encoder is None
