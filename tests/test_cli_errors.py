"""Bad input and Ctrl-C through the real CLI: one line on stderr, a non-zero exit, no traceback,
and nothing left behind that looks like a finished result."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vaimitate.cli import app

runner = CliRunner()


def one_line_error(args: list[str], message: str, code: int = 2) -> None:
    res = runner.invoke(app, args)
    assert res.exit_code == code, res.output
    assert res.stdout == "", res.stdout
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.stderr
    assert "Traceback" not in res.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["evaluate", "--trials", "0"], "--trials must be at least 1, got 0"),
        (["evaluate", "--trials", "-2"], "--trials must be at least 1, got -2"),
        (["collect", "--shards", "3:1"], "--shards 3:1: need 0 <= START < END"),
        (["collect", "--shards", "2:2"], "--shards 2:2: need 0 <= START < END"),
        (["collect", "--workers", "0", "--steps", "10"], "--workers must be at least 1"),
        (["evaluate", "--workers", "0"], "--workers must be at least 1, got 0"),
        (["evaluate", "--part", "0/2"], "--part 0/2: need 1 <= K <= N"),
        (["evaluate", "--part", "half"], "--part must be K/N (e.g. 1/4), got 'half'"),
        (["fit", "--stage", "bogus"], "unknown stage 'bogus' (valid: all, main, reach)"),
        (["evaluate", "--config", "missing.yaml"], "config file missing.yaml not found"),
        (["evaluate", "--config", "nosuch"], "config 'nosuch' not found: no such file, nor a"),
        (["collect", "--config", "nosuch"], "nor a name in configs/collect/ ("),
    ],
)
def test_bad_input_is_one_line_on_stderr(tmp_path: Path, args: list[str], message: str) -> None:
    out = "--runs" if args[0] in ("fit", "evaluate") else "--out"
    one_line_error([*args, out, str(tmp_path / "o")], message)
    assert not (tmp_path / "o").exists()


def test_random_agent_without_a_checkpoint_says_why(tmp_path: Path) -> None:
    one_line_error(
        ["evaluate", "--agent", "random", "--runs", str(tmp_path / "runs")],
        "agent 'random' stops by a checkpoint's stop rule",
    )


def test_random_agent_takes_the_latest_runs_stop_rule(
    tiny_checkpoints: dict[str, Path], tmp_path: Path
) -> None:
    import json

    runs = tiny_checkpoints["ours"].parents[2]
    out = tmp_path / "e"
    args = ["evaluate", "--agent", "random", "--runs", str(runs), "--trials", "1"]
    res = runner.invoke(app, [*args, "--set", "max_steps=2", "--videos", "0", "--out", str(out)])
    assert res.exit_code == 0, res.output
    rows = json.loads((out / "summary.json").read_text())["rows"]
    assert [r["method"] for r in rows] == ["Random"] and rows[0]["stop_threshold"] is not None


def wait_for(ready: Callable[[], bool], what: str, limit: float = 120.0) -> None:
    """Poll ``ready`` (the file system, a process's output) until it holds; the limit is only a
    guard against a hang, never what the test waits on."""
    deadline = time.monotonic() + limit
    while not ready():
        assert time.monotonic() < deadline, f"gave up waiting for {what}"
        time.sleep(0.05)


def children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (Linux: /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # it ended while we looked
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def alive(pid: int) -> bool:
    """Whether process ``pid`` still runs (a zombie, waiting for its reaper, does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def descendants(pid: int) -> list[int]:
    """Every process started by ``pid``, by its children in turn."""
    out = children(pid)
    for child in list(out):
        out += descendants(child)
    return out


def interrupt(proc: subprocess.Popen) -> tuple[str, str]:
    """Ctrl-C as a terminal sends it: SIGINT to the command's whole process group."""
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (proc.returncode, out, err)
    assert "Traceback" not in err and "Traceback" not in out, err
    return out, err


def vaimitate(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "vaimitate", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a command typed in a terminal
    )


@pytest.mark.slow
def test_ctrl_c_stops_collect_and_keeps_only_complete_shards(tmp_path: Path) -> None:
    out = tmp_path / "d"
    args = ["--steps", "400", "--set", "shard_size=25", "--workers", "2", "--out", str(out)]
    proc = vaimitate("collect", *args)
    wait_for(lambda: any(out.glob("shard-*.h5")), "a complete shard")
    _, err = interrupt(proc)
    assert err.strip().splitlines() == [
        "interrupted: complete shards are kept; rerun the same command to resume"
    ]
    assert not (out / "manifest.json").exists()  # the dataset is not complete
    assert 1 <= len(list(out.glob("shard-*.h5"))) < 16


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_ctrl_c_stops_evaluate_and_leaves_no_output(
    tiny_checkpoints: dict[str, Path], tmp_path: Path, workers: int
) -> None:
    out = tmp_path / "e"
    # a stop threshold no view is under: every trial takes its 150 actions
    ckpt = str(tiny_checkpoints["ours"])
    args = ["--agent", "ours", "--trials", "2", "--set", "stop_threshold=1e-6", "--out", str(out)]
    proc = vaimitate("evaluate", "--checkpoint", ckpt, "--workers", str(workers), *args)
    assert proc.stdout is not None
    first = proc.stdout.readline()  # stdout is a pipe: a line per agent and episode
    assert first.startswith("trials "), first
    started = descendants(proc.pid)  # the workers and their fork server
    assert len(started) >= (3 if workers > 1 else 0), started
    _, err = interrupt(proc)
    assert err.strip().splitlines() == [
        "interrupted: nothing was written (a run's outputs are written whole)"
    ]
    assert not out.exists(), list(out.rglob("*"))
    wait_for(lambda: not any(alive(p) for p in started), "every worker to stop")


@pytest.mark.slow
def test_evaluate_workers_stop_when_their_parent_is_killed(
    tiny_checkpoints: dict[str, Path], tmp_path: Path
) -> None:
    # trials of 400 actions: a worker that only stopped at its trial's end would take seconds
    ckpt = str(tiny_checkpoints["ours"])
    args = ["--agent", "ours", "--trials", "1", "--set", "stop_threshold=1e-6", "--workers", "2"]
    args += ["--set", "max_steps=400", "--out", str(tmp_path / "e")]
    proc = vaimitate("evaluate", "--checkpoint", ckpt, *args)
    assert proc.stdout is not None
    assert proc.stdout.readline().startswith("trials ")  # the workers are playing
    started = descendants(proc.pid)
    assert len(started) >= 3, started
    os.kill(proc.pid, signal.SIGKILL)  # no Ctrl-C to handle: the workers must notice alone
    proc.communicate(timeout=60)
    wait_for(lambda: not any(alive(p) for p in started), "the orphaned workers to stop", 15)
    assert not (tmp_path / "e" / "trials.json").exists()
