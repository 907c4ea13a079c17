"""A run split into parts (``vaimitate evaluate --part K/N``, e.g. on several machines) and
merged back (``vaimitate evaluate-merge DIR...``) into the same files a single run writes.

Part K of N plays every N-th trial from the (K-1)-th, so each part gets a share of every agent.
Its folder holds part.json (the run's record, see report.run_record, and the part's results)
and its videos, never a table: a part never looks like a finished run. The merge refuses parts
of different runs (checkpoints, agents, config, seed, episodes or world differ) and an
incomplete or doubled set.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from vaimitate.config import ConfigError
from vaimitate.navigate.report import staged, write_report
from vaimitate.navigate.runner import Result, Unit

PART = "part.json"


class MergeError(ValueError):
    """Parts that do not make one run; the message says which and why."""


def parse_part(text: str) -> tuple[int, int]:
    """``K/N`` -> (K, N), 1 <= K <= N."""
    try:
        k, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise ConfigError(f"--part must be K/N (e.g. 1/4), got '{text}'") from None
    if not 1 <= k <= n:
        raise ConfigError(f"--part {text}: need 1 <= K <= N")
    return k, n


def part_units(units: list[Unit], part: tuple[int, int]) -> list[Unit]:
    """The K-th of N slices: every N-th unit from the (K-1)-th."""
    k, n = part
    return units[k - 1 :: n]


def write_part(
    out: Path,
    record: dict[str, Any],
    part: tuple[int, int],
    results: list[Result],
    timing: dict[str, Any],
) -> None:
    results = sorted(results, key=lambda r: r.index)
    doc = {"part": list(part), "run": record, "timing": timing, "results": results}
    (out / PART).write_text(json.dumps(doc))


def _read(folder: Path) -> dict[str, Any]:
    path = folder / PART
    if not path.is_file():
        raise MergeError(f"{folder} holds no {PART} (not a finished `evaluate --part` run)")
    try:
        doc = json.loads(path.read_text())
        doc["results"] = [Result(*r) for r in doc["results"]]
    except (ValueError, TypeError, KeyError) as e:
        raise MergeError(f"{path} is not a part file ({e})") from None
    return doc


def _difference(a: dict[str, Any], b: dict[str, Any]) -> str:
    """What differs between two runs' records, in a few words."""
    for key in [*a, *(k for k in b if k not in a)]:
        if a.get(key) == b.get(key):
            continue
        if key == "config":
            keys = sorted(k for k in {**a[key], **b[key]} if a[key].get(k) != b[key].get(k))
            return "config (" + ", ".join(keys) + ")"
        return {"agents": "agents", "methods": "agents"}.get(key, key)
    return ""


def check_parts(folders: list[Path], docs: list[dict[str, Any]]) -> None:
    """A MergeError unless the parts are exactly 1..N of one run."""
    first, n = docs[0], docs[0]["part"][1]
    seen: dict[int, Path] = {}
    for folder, doc in zip(folders, docs, strict=True):
        if doc["run"] != first["run"]:
            what = _difference(first["run"], doc["run"])
            raise MergeError(
                f"{folder} is a part of another run than {folders[0]} (they differ in {what})"
            )
        k, m = doc["part"]
        if m != n:
            raise MergeError(f"{folder} is part {k}/{m}, {folders[0]} part {first['part'][0]}/{n}")
        if k in seen:
            raise MergeError(f"part {k}/{n} given twice: {seen[k]} and {folder}")
        seen[k] = folder
    missing = [f"{k}/{n}" for k in range(1, n + 1) if k not in seen]
    if missing:
        raise MergeError(f"part {', '.join(missing)} missing: merge needs all {n} parts")


def merge(folders: list[Path], out: Path) -> dict[str, Any]:
    """Write the whole run's table.md, trials.json, summary.json, figures (and the parts'
    videos) into ``out``, the same as one run would; returns the summary."""
    if not folders:
        raise MergeError("evaluate-merge needs the parts' folders")
    docs = [_read(f) for f in folders]
    check_parts(folders, docs)
    results = [r for doc in docs for r in doc["results"]]
    record = docs[0]["run"]
    total = len(record["methods"]) * len(record["episodes"]) * record["config"]["trials"]
    if sorted(r.index for r in results) != list(range(total)):
        raise MergeError(f"the parts hold {len(results)} trials, not the run's {total} once each")
    with staged(out) as stage:
        for folder in folders:
            for video in sorted(folder.glob("video-*.gif")):
                shutil.copyfile(video, stage / video.name)
        summary = write_report(stage, record, results)
        timing = {"parts": {str(f): d["timing"] for f, d in zip(folders, docs, strict=True)}}
        (stage / "timing.json").write_text(json.dumps(timing, indent=1))
    return summary
