"""The main job end to end, timed: collect, the default fit (its main and reach stages), and the
nav agent's goal-finding trials on the canonical episodes.

    python bench/bench_main.py                       # 70,000 steps, as the README's figure
    python bench/bench_main.py --steps 600 --config tiny --trials 1 --set max_steps=5  # smoke

Each step is the real CLI in a subprocess (``python -m vaimitate``), into a fresh folder under
``--work``; the script prints each step's wall time, the total, and the ratio of the total to
the README's goal (25 minutes on 2 cores). The bare path it is set against is the sum of its own
parts: the ratio of each step to the total says where a user waits.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

GOAL_S = 25 * 60
"""the issue's goal for the whole job on 2 cores"""


def run(name: str, args: list[str], log: Path) -> float:
    """Wall seconds of ``vaimitate ARGS``; its output goes to ``log``; a failure stops the job."""
    start = time.perf_counter()
    with log.open("w") as out:
        proc = subprocess.run([sys.executable, "-m", "vaimitate", *args], stdout=out, stderr=out)
    took = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"error: {name} failed (exit {proc.returncode}); see {log}")
    print(f"{name:<10} {took:8.1f} s", flush=True)
    return took


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=70_000, help="exploration steps")
    ap.add_argument("--epochs", type=int, default=None, help="fit epochs (default: fit's)")
    ap.add_argument("--encoder-steps", type=int, default=None, help="reach.encoder_steps")
    ap.add_argument("--trials", type=int, default=5, help="trials per canonical episode")
    ap.add_argument("--config", default=None, help="fit config (a name in configs/fit/)")
    ap.add_argument("--set", action="append", default=[], help="an evaluate key=value")
    ap.add_argument("--work", type=Path, default=Path("bench-main"), help="a folder it replaces")
    args = ap.parse_args(argv)
    shutil.rmtree(args.work, ignore_errors=True)
    args.work.mkdir(parents=True)
    data, runs = args.work / "data", args.work / "runs"
    fit = ["fit", "--data", str(data), "--runs", str(runs), "--name", "main"]
    fit += ["--max-epochs", str(args.epochs)] if args.epochs else []
    fit += ["--config", args.config] if args.config else []
    fit += ["--set", f"reach.encoder_steps={args.encoder_steps}"] if args.encoder_steps else []
    ckpt = runs / "main" / "checkpoints" / "last.ckpt"
    evaluate = ["evaluate", "--agent", "nav", "--checkpoint", str(ckpt), "--episodes", "default"]
    evaluate += ["--trials", str(args.trials), "--videos", "0", "--out", str(args.work / "eval")]
    evaluate += [a for kv in args.set for a in ("--set", kv)]
    times = {
        "collect": run(
            "collect",
            ["collect", "--steps", str(args.steps), "--out", str(data)],
            args.work / "collect.log",
        ),  # fmt: skip
        "fit": run("fit", fit, args.work / "fit.log"),
        "evaluate": run("evaluate", evaluate, args.work / "evaluate.log"),
    }
    total = sum(times.values())
    summary = json.loads((args.work / "eval" / "summary.json").read_text())
    res = {
        "steps": args.steps,
        "seconds": {k: round(v, 1) for k, v in times.items()},
        "total_s": round(total, 1),
        "share": {k: round(v / total, 3) for k, v in times.items()},
        "ratio_to_goal": round(total / GOAL_S, 3),
        "successes": {r["method"]: f"{r['successes']}/{r['trials']}" for r in summary["rows"]},
    }
    print(f"{'total':<10} {total:8.1f} s  ({total / 60:.1f} min; ratio to the 25-min goal "
          f"{res['ratio_to_goal']})")  # fmt: skip
    print(json.dumps(res, indent=1))
    return res


if __name__ == "__main__":
    main()
