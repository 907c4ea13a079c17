"""The data commands end to end: Typer's CliRunner, and a real subprocess killed with SIGKILL."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from vaimitate.cli import app
from vaimitate.config import CollectConfig, EnvConfig, EvalConfig, FitConfig
from vaimitate.data import schema
from vaimitate.data.collect import collect

from .test_cli_errors import alive, children, wait_for
from .test_data import arrays

runner = CliRunner()


def run(*args: str) -> tuple[int, str]:
    res = runner.invoke(app, list(args))
    return res.exit_code, res.output


def test_collect_info_validate_render(tmp_path: Path) -> None:
    out = tmp_path / "d"
    code, text = run(
        "collect", "--steps", "60", "--out", str(out), "--workers", "1", "--set", "shard_size=30"
    )
    assert code == 0, text
    assert "60 transitions in 2 shards" in text
    code, text = run("data", "info", str(out))
    assert code == 0 and "transitions" in text and "forward" in text
    code, text = run("data", "validate", str(out))
    assert code == 0 and "2 shards valid" in text
    code, text = run("data", "render", str(out))
    assert code == 0, text
    for name in ("map.png", "segment-0-0.png", "segment-0-0.gif"):
        assert (out / "figures" / name).stat().st_size > 1000


@pytest.mark.parametrize(
    "args, message",
    [
        (["collect", "--steps", "0"], "--steps must be positive"),
        (["collect", "--steps", "-5"], "--steps must be positive"),
        (["collect", "--steps", "10", "--set", "shard_sise=3"], "unknown config key 'shard_sise'"),
        (["collect", "--steps", "10", "--set", "env.room=attic"], "room layout 'attic' not found"),
        (["collect", "--steps", "10", "--shards", "3"], "--shards must be START:END"),
    ],
)
def test_collect_bad_input_is_one_line(tmp_path: Path, args: list[str], message: str) -> None:
    code, text = run(*args, "--out", str(tmp_path / "d"))
    assert code == 2
    assert message in text and "Traceback" not in text
    assert len(text.strip().splitlines()) == 1


def test_collect_unwritable_folder(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, text = run("collect", "--steps", "10", "--out", str(blocker / "sub"))
    assert code == 2 and "cannot write to" in text and "Traceback" not in text


def test_data_commands_on_bad_folders(tmp_path: Path, dataset_copy: Path) -> None:
    code, text = run("data", "validate", str(tmp_path / "empty"))
    assert code == 2 and "does not exist" in text
    (tmp_path / "empty").mkdir()
    code, text = run("data", "info", str(tmp_path / "empty"))
    assert code == 2 and "no complete shards" in text
    (dataset_copy / "shard-00001.h5").write_text("garbage")
    with h5py.File(dataset_copy / "shard-00002.h5", "r+") as f:
        f.attrs["format_version"] = 7
    code, text = run("data", "validate", str(dataset_copy))
    assert code == 1 and "Traceback" not in text
    lines = text.strip().splitlines()
    assert lines == [
        "shard-00001.h5: not a readable HDF5 file (truncated or corrupt)",
        "shard-00002.h5: schema version 7 is not supported (this vaimitate reads version 1)",
    ]


@pytest.mark.slow
def test_sigkill_mid_collect_then_resume_equals_uninterrupted(tmp_path: Path) -> None:
    cfg = CollectConfig(steps=200, shard_size=25, seed=11)  # 8 shards, as 400 in 50s did
    ref = tmp_path / "ref"
    collect(ref, EnvConfig(), cfg, workers=2, warn=lambda m: None)
    out = tmp_path / "killed"
    cmd = [
        sys.executable,
        "-m",
        "vaimitate",
        "collect",
        "--steps",
        "200",
        "--seed",
        "11",
        "--set",
        "shard_size=25",
        "--workers",
        "2",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # a complete shard: each is written to a temporary file and renamed when whole
    wait_for(lambda: any(out.glob("shard-*.h5")), "a complete shard")
    workers = children(proc.pid)
    os.kill(proc.pid, signal.SIGKILL)  # the main process only: its workers must notice and stop
    proc.wait()
    # an orphaned worker stops at the end of its shard, before writing it; one caught writing
    # finishes: count the shards once every worker is gone
    wait_for(lambda: not any(alive(w) for w in workers), "the orphaned workers to stop")
    done = len(list(out.glob("shard-*.h5")))
    assert 1 <= done < 8, "kill came too late to test a resume"
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    a, b = arrays(out), arrays(ref)
    for name in schema.FIELDS:
        np.testing.assert_array_equal(a[name], b[name])
    assert not list(out.glob("*.tmp-*"))


@pytest.mark.parametrize(
    ("command", "shown"),
    [
        (["collect"], [CollectConfig.steps, CollectConfig.seed]),
        (["fit"], [FitConfig.loss, FitConfig.fusion, FitConfig.model, FitConfig.max_epochs]),
        (["evaluate"], [EvalConfig.trials, "results/eval-TIME"]),
    ],
)
def test_help_shows_the_config_defaults(command: list[str], shown: list[object]) -> None:
    # Rich reads "[default: 5]" as a markup tag and drops it, so the help says "(default: 5)".
    result = runner.invoke(app, [*command, "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0
    text = " ".join(result.output.split())
    for value in shown:
        assert f"(default: {value})" in text, value


def test_every_option_has_its_own_one_line_help() -> None:
    import typer

    commands = typer.main.get_command(app).commands
    for name in ("collect", "fit", "evaluate", "evaluate-merge"):
        for param in commands[name].params:
            if param.name == "help":
                continue
            text = getattr(param, "help", None)
            assert text and "\n" not in text and len(text) <= 120, (name, param.name, text)
    sets = {n: next(p.help for p in commands[n].params if p.name == "overrides") for n in commands
            if n in ("collect", "fit", "evaluate")}  # fmt: skip
    assert "env.KEY" in sets["collect"] and "reach.KEY" in sets["fit"]
    assert "nav.KEY" in sets["evaluate"] and len(set(sets.values())) == 3
    assert all("env." not in sets[n] for n in ("fit", "evaluate"))


def test_collect_help_shows_one_default_for_workers() -> None:
    result = runner.invoke(app, ["collect", "--help"], env={"COLUMNS": "200"})
    line = next(ln for ln in result.output.splitlines() if "--workers" in ln)
    assert "(default: CPU cores)" in line and line.count("default") == 1, line
