"""An evaluation's outputs: Table IV and the failure breakdown (table.md), every trial
(trials.json), the rows and config (summary.json) and the figures, written whole or not at all.

They are a pure function of the run's record (``run_record``: config, world, checked episodes,
the agents' stop thresholds and graphs) and its trials' results, so a run in one process, in
many, or merged from parts (merge.py) writes the same bytes. Wall times go to timing.json.

Everything a run writes goes first into a hidden folder inside ``--out``; only when the run ends
without error do its files move into ``--out``, the ones that say a run is complete last. An
interrupted or failed run leaves nothing behind that looks like a result.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from vaimitate.config import to_dict
from vaimitate.learn.system import VARSystem
from vaimitate.navigate.agents import Agent
from vaimitate.navigate.diagnosis import GraphTruth
from vaimitate.navigate.episodes import Episode
from vaimitate.navigate.plots import similarity_figure, trajectory_maps
from vaimitate.navigate.runner import Plan, Result, similarity_names
from vaimitate.navigate.trials import Trial, failures, table

LAST = ("part.json", "trials.json", "summary.json", "table.md")
"""moved into place last: a folder holding these holds a whole run"""


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def run_record(
    plan: Plan,
    agents: list[Agent],
    systems: list[VARSystem],
    truths: list[GraphTruth | None],
    checkpoints: list[Path],
    requested: list[str],
) -> dict[str, Any]:
    """Everything the report needs besides the trials, as plain JSON; two parts of one run have
    equal records (the checkpoints by content, not by path)."""
    methods = []
    for agent, truth in zip(agents, truths, strict=True):
        stopper = getattr(agent, "stopper", None)
        methods.append(
            {
                "method": agent.name,
                "stop_threshold": round(float(stopper.system.stop_threshold), 4)
                if stopper
                else None,
                "closures": len(truth.pairs) if truth is not None else None,
                "closure_precision": truth.precision if truth is not None else None,
            }
        )
    record = {
        "checkpoints": [sha256(p) for p in checkpoints],
        "agents": requested,
        "methods": methods,
        "similarity": similarity_names(systems),
        "config": to_dict(plan.cfg),
        "episodes": [vars(ep) for ep in plan.episodes],
        "env": plan.env,
        "videos": plan.videos,
    }
    return json.loads(json.dumps(record))  # as a part file reads it back: tuples are lists


def write_report(out: Path, record: dict[str, Any], results: list[Result]) -> dict[str, Any]:
    """table.md, trials.json, summary.json and the figures of a whole run into ``out``;
    returns the summary."""
    results = sorted(results, key=lambda r: r.index)
    trials = [Trial(**{k: v for k, v in r.trial.items() if k != "spl"}) for r in results]
    episodes = [
        Episode(d["name"], tuple(d["start"]), tuple(d["goal"]), d["path"])
        for d in record["episodes"]
    ]
    md, rows = table(trials, [ep.name for ep in episodes])
    fail_md, fail_rows = failures(trials)
    md += "\n\nFailures by cause (`diagnosis.py`), out of each method's trials:\n\n"
    md += fail_md
    info = {m["method"]: m for m in record["methods"]}
    for row, causes in zip(rows, fail_rows, strict=True):
        row.update({k: v for k, v in info[row["method"]].items() if k != "method"})
        row["causes"] = {c: n for c, n in causes.items() if c not in ("method", "trials")}
    figures = [p.name for p in trajectory_maps(record["env"], episodes, trials, out)]
    views = sum(r.views for r in results)
    for i, name in enumerate(record["similarity"]):
        if name is None or not views:
            continue
        # the mean over every view of the run, summed in trials.json's order
        sim = sum(np.asarray(r.similarity[i]) * r.views for r in results if r.views) / views
        similarity_figure(sim, f"{name}: action similarity", out / f"similarity-{name}.png")
        figures.append(f"similarity-{name}.png")
    summary = {
        "config": record["config"],
        "episodes": record["episodes"],
        "rows": rows,
        "figures": figures,
    }
    (out / "table.md").write_text(md + "\n")
    (out / "trials.json").write_text(json.dumps([r.trial for r in results]))
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


@contextmanager
def staged(out: Path) -> Iterator[Path]:
    """A hidden folder to write a run's files into; they move into ``out`` when the block ends
    without error, and the folder is removed either way (``out`` too if it was made for us).
    SIGTERM ends the block as Ctrl-C does (in the main thread, where signals are handled)."""
    main = threading.current_thread() is threading.main_thread()
    old_term = signal.signal(signal.SIGTERM, _raise_interrupt) if main else None
    try:
        with _staged(out) as stage:
            yield stage
    finally:
        if main:
            signal.signal(signal.SIGTERM, old_term)


@contextmanager
def _staged(out: Path) -> Iterator[Path]:
    made = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".partial-", dir=out))
    try:
        yield stage
        publish(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if made:
            try:
                out.rmdir()
            except OSError:  # something else was written there meanwhile: leave it
                pass
        raise


def publish(stage: Path, out: Path) -> None:
    """Move ``stage``'s files into ``out`` (the ``LAST`` ones last) and remove ``stage``."""
    rank = {name: i + 1 for i, name in enumerate(LAST)}
    for f in sorted(stage.iterdir(), key=lambda p: (rank.get(p.name, 0), p.name)):
        os.replace(f, out / f.name)
    stage.rmdir()
