"""`evaluate --workers N` and `--part K/N` + `evaluate-merge`: the bytes of one process."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vaimitate.cli import app
from vaimitate.navigate.merge import MergeError, check_parts, parse_part, part_units
from vaimitate.navigate.runner import Unit

runner = CliRunner()
OUTPUTS = ("trials.json", "summary.json", "table.md")


def outputs(out: Path) -> dict[str, bytes]:
    return {name: (out / name).read_bytes() for name in OUTPUTS}


def files(out: Path) -> set[str]:
    return {p.name for p in out.iterdir()} - {"timing.json"}


def evaluate(ckpt: Path, out: Path, *extra: str) -> str:
    args = ["evaluate", "--checkpoint", str(ckpt), "--trials", "2", "--out", str(out)]
    args += ["--agent", "random", "--agent", "ours", "--agent", "nav"]
    args += ["--set", "max_steps=8", "--set", "min_path=1", *extra]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    return res.stdout


def test_a_part_is_every_nth_trial() -> None:
    units = [Unit(i, 0, 0, i) for i in range(7)]
    parts = [part_units(units, (k, 3)) for k in (1, 2, 3)]
    assert [[u.index for u in p] for p in parts] == [[0, 3, 6], [1, 4], [2, 5]]
    assert parse_part("2/3") == (2, 3)
    for bad in ("0/3", "4/3", "2", "a/b"):
        with pytest.raises(ValueError, match="--part"):
            parse_part(bad)


def test_parts_of_other_runs_are_refused_saying_what_differs() -> None:
    run = {"checkpoints": ["aa"], "agents": ["nav"], "config": {"seed": 0, "trials": 2}}
    run |= {"episodes": [{"name": "A"}], "env": {}, "videos": 1}
    for change, what in (
        ({"checkpoints": ["bb"]}, "checkpoints"),
        ({"config": {"seed": 0, "trials": 3}}, "config (trials)"),
        ({"episodes": [{"name": "B"}]}, "episodes"),
        ({"agents": ["ours"]}, "agents"),
    ):
        docs = [{"part": [1, 2], "run": run}, {"part": [2, 2], "run": {**run, **change}}]
        with pytest.raises(MergeError, match=re.escape(f"(they differ in {what})")):
            check_parts([Path("p1"), Path("p2")], docs)
    with pytest.raises(MergeError, match="p2 is part 2/3, p1 part 1/2"):
        check_parts(
            [Path("p1"), Path("p2")], [{"part": [1, 2], "run": run}, {"part": [2, 3], "run": run}]
        )


@pytest.mark.slow
def test_workers_and_merged_parts_write_the_bytes_of_one_process(
    tiny_checkpoints: dict[str, Path], tmp_path: Path
) -> None:
    ckpt = tiny_checkpoints["ours"]
    evaluate(ckpt, tmp_path / "one", "--workers", "1")
    log = evaluate(ckpt, tmp_path / "two", "--workers", "2")
    one = outputs(tmp_path / "one")
    assert outputs(tmp_path / "two") == one
    assert files(tmp_path / "two") == files(tmp_path / "one")  # the same videos and figures
    assert json.loads((tmp_path / "two" / "timing.json").read_text())["workers"] == 2
    # the progress lines count the trials done across the workers: each pair once, 24 in all
    lines = re.findall(r"^trials (\d+)/24  (\S+)  episode (\S+)", log, re.M)
    assert len(lines) == 12 and len({(m, e) for _, m, e in lines}) == 12
    assert sorted(int(n) for n, _, _ in lines)[-1] == 24

    parts = [tmp_path / f"part{k}" for k in (1, 2, 3)]
    for k, (folder, workers) in enumerate(zip(parts, ("2", "1", "1"), strict=True), start=1):
        log = evaluate(ckpt, folder, "--workers", workers, "--part", f"{k}/3")
        assert f"part {k}/3 written to {folder}/" in log
        assert not any((folder / name).exists() for name in OUTPUTS)  # a part is no result
    merged = tmp_path / "merged"
    res = runner.invoke(app, ["evaluate-merge", *map(str, parts[::-1]), "--out", str(merged)])
    assert res.exit_code == 0, res.output
    assert outputs(merged) == one
    assert files(merged) == files(tmp_path / "one")

    # parts of another run, or not all of them, are refused in one line
    other = tmp_path / "other"
    evaluate(ckpt, other, "--workers", "1", "--part", "3/3", "--set", "seed=7")
    for folders, message in (
        ([*parts[:2], other], "is a part of another run than"),
        (parts[:2], "part 3/3 missing"),
        ([*parts, parts[1]], "part 2/3 given twice"),
        ([*parts, tmp_path / "one"], "holds no part.json"),
    ):
        res = runner.invoke(app, ["evaluate-merge", *map(str, folders), "--out", str(tmp_path)])
        assert res.exit_code == 2 and message in res.stderr, res.output
        assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.output
    res = runner.invoke(app, ["evaluate-merge", *map(str, [*parts[:2], other]), "--out", "x"])
    assert "(they differ in config (seed))" in res.stderr and not Path("x").exists()
