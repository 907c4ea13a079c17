"""Evaluation speed: the nav agent on the extended episodes, one worker process against two.

    python bench/bench_evaluate.py runs/nav-ours-s0/checkpoints/last.ckpt

Each run is the full command (`vaimitate evaluate --agent nav --episodes extended --videos 0
--workers N`) in a subprocess, timed end to end: imports, the agents' build, every trial, the
report. The nav agent's caches (features, closures, metric map) are built before either run, so
neither pays for them. Both runs must write the same trials.json, which is checked. ``--set``
passes settings on (``--set max_steps=5 --trials 1`` for a smoke run on a tiny checkpoint).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from vaimitate.config import EvalConfig, load


def warm(checkpoint: Path, overrides: list[str]) -> None:
    """Build the nav agent once here, so that its caches exist before the timed runs."""
    from vaimitate.navigate.evaluate import build_agents

    build_agents(["nav"], [checkpoint], load(EvalConfig, None, overrides))


def timed(checkpoint: Path, workers: int, args: argparse.Namespace, out: Path) -> float:
    """Wall seconds of one `vaimitate evaluate` with ``workers`` processes."""
    cmd = [sys.executable, "-m", "vaimitate", "evaluate", "--checkpoint", str(checkpoint)]
    cmd += ["--agent", "nav", "--episodes", args.episodes, "--trials", str(args.trials)]
    cmd += ["--videos", "0", "--workers", str(workers), "--out", str(out)]
    for o in args.set:
        cmd += ["--set", o]
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path, help="a fit checkpoint with its reach heads")
    ap.add_argument("--episodes", default="extended")
    ap.add_argument("--trials", type=int, default=EvalConfig.trials)
    ap.add_argument("--set", action="append", default=[], help="an evaluate key=value")
    args = ap.parse_args(argv)
    warm(args.checkpoint, args.set)
    with tempfile.TemporaryDirectory(prefix="bench-evaluate-") as tmp:
        one = timed(args.checkpoint, 1, args, Path(tmp) / "one")
        two = timed(args.checkpoint, 2, args, Path(tmp) / "two")
        same = (Path(tmp) / "one" / "trials.json").read_bytes() == (
            Path(tmp) / "two" / "trials.json"
        ).read_bytes()
        trials = len(json.loads((Path(tmp) / "one" / "trials.json").read_text()))
    res = {
        "checkpoint": str(args.checkpoint),
        "episodes": args.episodes,
        "trials": trials,
        "cpu_count": os.cpu_count(),
        "workers_1_s": round(one, 1),
        "workers_2_s": round(two, 1),
        "speedup_2_vs_1_workers": round(one / two, 3),
        "same_trials": same,
    }
    print(json.dumps(res, indent=1))
    print(
        f"nav on {args.episodes}: --workers 1 {one:.1f} s, --workers 2 {two:.1f} s, "
        f"ratio {one / two:.2f}x (same trials.json: {same})"
    )
    return res


if __name__ == "__main__":
    main()
