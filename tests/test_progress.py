"""What `collect` and `evaluate` print into a log: a few complete lines, no bar redraws."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from vaimitate.cli.progress import CollectLines, TrialLines, clock
from vaimitate.data.collect import Task

COLLECT_LINE = re.compile(
    r"collect (\d+)/(\d+) shards  (\d+)/(\d+) steps  [\d,.]+ steps/s  "
    r"elapsed \d+:\d\d:\d\d  ETA \d+:\d\d:\d\d"
)
TRIAL_LINE = re.compile(
    r"trials (\d+)/(\d+)  (\S+)  episode (\S+)  (\d+)/(\d+) successes  agent (\d+)/(\d+)  "
    r"elapsed \d+:\d\d:\d\d"
)


def test_collect_prints_a_line_per_shard_or_per_tenth_whichever_is_rarer() -> None:
    for shards, want in ((3, [1, 2, 3]), (35, [4, 7, 11, 14, 18, 21, 25, 28, 32, 35])):
        lines: list[str] = []
        tasks = [Task(i, 100) for i in range(shards)]
        progress = CollectLines(tasks, echo=lines.append)
        for t in tasks:
            progress(t)
        done = [COLLECT_LINE.fullmatch(ln) for ln in lines]
        assert all(done), lines
        assert [int(m[1]) for m in done] == want
        assert [int(m[3]) for m in done] == [100 * n for n in want]
        assert {(int(m[2]), int(m[4])) for m in done} == {(shards, 100 * shards)}
    assert clock(3725.4) == "1:02:05"


def test_evaluate_prints_a_line_when_an_agent_finishes_an_episode() -> None:
    lines: list[str] = []
    progress = TrialLines(echo=lines.append)
    plan = [(m, e) for m in ("Random", "Ours") for e in ("A", "B") for _ in range(2)]
    progress.begin(plan)
    # trials finish out of order (workers): a line only once a pair's trials are all in
    order = [0, 4, 1, 2, 5, 6, 7, 3]
    for i in order:
        method, episode = plan[i]
        progress.done({"method": method, "episode": episode, "success": i in (1, 4, 5)})
    got = [TRIAL_LINE.fullmatch(ln) for ln in lines]
    assert all(got), lines
    assert [(m[1], m[3], m[4], m[5], m[6], m[7], m[8]) for m in got] == [
        ("3", "Random", "A", "1", "2", "1", "2"),
        ("5", "Ours", "A", "2", "2", "2", "2"),
        ("7", "Ours", "B", "0", "2", "2", "4"),
        ("8", "Random", "B", "0", "2", "1", "4"),
    ]


def run_logged(args: list[str]) -> str:
    """stdout and stderr of a real `vaimitate` command, its stdout a pipe as in CI or nohup."""
    proc = subprocess.run(
        [sys.executable, "-m", "vaimitate", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout
    assert "\r" not in proc.stdout and "━" not in proc.stdout  # no bar, no redraws
    return proc.stdout


@pytest.mark.slow
def test_collect_into_a_log(tmp_path: Path) -> None:
    out = run_logged(["collect", "--config", "tiny", "--workers", "2", "--out", str(tmp_path)])
    lines = out.strip().splitlines()
    done = [COLLECT_LINE.fullmatch(ln) for ln in lines[:-1]]
    assert all(done), lines
    assert [(m[1], m[2], m[3], m[4]) for m in done] == [
        ("1", "3", "200", "600"),
        ("2", "3", "400", "600"),
        ("3", "3", "600", "600"),
    ]
    assert lines[-1].startswith(f"{tmp_path}: 600 transitions in 3 shards")


@pytest.mark.slow
def test_evaluate_into_a_log(tiny_checkpoints: dict[str, Path], tmp_path: Path) -> None:
    ckpt = str(tiny_checkpoints["ours"])
    args = ["evaluate", "--checkpoint", ckpt, "--agent", "random", "--agent", "ours"]
    out = run_logged(
        [*args, "--trials", "2", "--set", "max_steps=3", "--videos", "0", "--workers", "1"]
        + ["--out", str(tmp_path)]
    )
    got = [m for ln in out.splitlines() if (m := TRIAL_LINE.fullmatch(ln))]
    assert [(m[1], m[2], m[3], m[4], m[6], m[8]) for m in got] == [
        (str(2 * i), "16", method, episode, "2", str(2 * (i - 4 * j)))
        for j, method in enumerate(("Random", "Ours-C-N"))
        for i, episode in enumerate("ABCD", start=1 + 4 * j)
    ]
    assert "| Method |" in out and f"written to {tmp_path}/" in out
