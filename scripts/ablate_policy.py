"""The policy ablation (issue 8): one fit per training choice, its goal-use figures, and its
closed-loop successes on the near-goal and dev episodes. Writes results/ablation/table.md.

    .venv/bin/python scripts/ablate_policy.py --data data/exploration --epochs 10 --seeds 0
    .venv/bin/python scripts/ablate_policy.py --rows today prev-none --seeds 0 1 2

Every finished (row, seed) is a line of the table, and a row with several seeds gets a line
with their trials pooled.

Runs that finished before (runs/abl-<row>-s<seed>/summary.json) are kept, and so are finished
evaluations; the table has every finished row, not only those asked for. Every setting is
chosen on these (near, dev) episodes; the canonical and extended files are evaluated only for
the rows picked here, with `vaimitate evaluate` afterwards.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import yaml

from vaimitate.navigate.trials import wilson

V = [sys.executable, "-m", "vaimitate"]
# row name -> fit arguments; every key off is today's behaviour ("today")
ROWS: dict[str, list[str]] = {
    "today": [],
    "prev-none": ["--set", "prev_action=none"],
    "prev-dropout": ["--set", "prev_action=dropout"],
    "horizon-40": ["--set", "goal_horizon=40"],
    # truncated BPTT: the LSTM state carried across a segment's consecutive windows
    "carry": ["--set", "policy_state=carry"],
    "lc-sum": ["--set", "consistency_units=sum"],
    "paper": ["--config", "paper"],
    # the ZSI baseline (a conventional forward model, no action-representation module) under
    # today's keys: Table IV's other policy row
    "zsi": ["--config", "zsi"],
    "lc-sum-aw0.1": ["--set", "consistency_units=sum", "--set", "action_weight=0.1"],
    "none+h40": ["--set", "prev_action=none", "--set", "goal_horizon=40"],
    "mlp-none": ["--set", "policy_net=mlp", "--set", "prev_action=none"],
    "mlp-none+h40": [
        *("--set", "policy_net=mlp", "--set", "prev_action=none", "--set", "goal_horizon=40")
    ],
    "mlp-none+h40+lc-sum": [
        *("--set", "policy_net=mlp", "--set", "prev_action=none"),
        *("--set", "goal_horizon=40", "--set", "consistency_units=sum"),
    ],
    "none+h40+lc-sum": [
        *("--set", "prev_action=none", "--set", "goal_horizon=40"),
        *("--set", "consistency_units=sum"),
    ],
    # a positive control, not the paper: the policy learns the move toward the goal by the
    # window's odometry (learn/homing.py) instead of the random explorer's action; no L_C (it
    # would pull the policy back to the recorded action) and no previous-action input (the
    # recorded a_{t-1} is not the move the agent made)
    "next-goal": ["--set", "next_goal_weight=1"],
    # the action term weighted by h^-p, h the steps to the goal: the last steps, where the
    # goal carries the action, count more (a softer `--last-only` of scripts/probes/policy.py)
    "horizon-w1": ["--set", "horizon_power=1"],
    "horizon-w2": ["--set", "horizon_power=2"],
    # the same weighting on the ZSI baseline: Table IV's comparison under the weighted loss
    "zsi-horizon-w2": ["--config", "zsi", "--set", "horizon_power=2"],
    "homing": [*("--set", "policy_target=odometry", "--set", "eta=0", "--set", "prev_action=none")],
    "mlp-homing": [
        *("--set", "policy_target=odometry", "--set", "eta=0", "--set", "prev_action=none"),
        *("--set", "policy_net=mlp"),
    ],
}
HORIZONS = (1, 2, 5, 10, 20)


def run(cmd: list[str], log: Path) -> None:
    with log.open("a") as f:
        f.write(" ".join(cmd) + "\n")
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def run_dir_of(name: str, seed: int) -> Path:
    return Path("runs") / f"abl-{name}-s{seed}"


def eval_dir_of(run_dir: Path, episodes: str) -> Path:
    return Path("results") / "ablation" / f"{run_dir.name}-{episodes}"


def fit_row(name: str, seed: int, args: argparse.Namespace, log: Path) -> Path:
    run_dir = run_dir_of(name, seed)
    if not (run_dir / "summary.json").exists():
        cmd = [*V, "fit", "--data", args.data, "--max-epochs", str(args.epochs)]
        cmd += ["--seed", str(seed), "--runs", "runs", "--name", run_dir.name, *ROWS[name]]
        # no reach stage: the policy rows never read it, and its pixel encoder costs ~20 min
        cmd += ["--set", "reach.enabled=false"]
        run(cmd, log)
    return run_dir


def eval_row(run_dir: Path, episodes: str, args: argparse.Namespace, log: Path) -> dict:
    out = eval_dir_of(run_dir, episodes)
    if not (out / "summary.json").exists():
        # the policy agent of the run's model (ours, or zsi for the baseline row)
        fit_cfg = yaml.safe_load((run_dir / "config.yaml").read_text()) or {}
        agent = (fit_cfg.get("fit") or {}).get("model", "ours")
        cmd = [*V, "evaluate", "--agent", agent, "--checkpoint"]
        cmd += [str(run_dir / "checkpoints" / "last.ckpt"), "--episodes", episodes]
        cmd += ["--trials", str(args.trials), "--out", str(out), "--videos", "0"]
        run(cmd, log)
    return json.loads((out / "summary.json").read_text())["rows"][0]


def finished(name: str, seed: int, episodes: list[str]) -> bool:
    done = run_dir_of(name, seed)
    return (done / "summary.json").exists() and all(
        (eval_dir_of(done, e) / "summary.json").exists() for e in episodes
    )


def successes(r: dict) -> str:
    """k/n [Wilson interval] of an evaluate row, from the counts: its ``ci95`` is rounded to
    three places, and rounding that again to two put 2/50's 0.1346 at 0.14."""
    k, n = r["successes"], r["trials"]
    lo, hi = wilson(k, n)
    return f"{k}/{n} [{lo:.2f}, {hi:.2f}]"


def row_cells(
    name: str, seed: int, args: argparse.Namespace, log: Path
) -> tuple[list[str], list[dict], float]:
    """(the table's cells for one fit, its evaluation rows per episode file, its switch-step
    accuracy)."""
    run_dir = fit_row(name, seed, args, log)
    s = json.loads((run_dir / "summary.json").read_text())
    m, g = s["metrics"], s["goal_use"]
    by_h = g["policy_acc_by_horizon"]
    cells = [name, str(seed), f"{m['val/policy_acc']:.3f}", f"{g['policy_acc_switch']:.3f}"]
    cells += [f"{g['policy_nll_switch']:.3f}"]
    cells += [f"{by_h[h - 1]:.3f}" if h <= len(by_h) else "–" for h in HORIZONS]
    cells += [f"{m['val/inverse_acc']:.3f}", f"{s['wall_seconds']:.0f}"]
    evals = [eval_row(run_dir, e, args, log) for e in args.episodes]
    return cells + [successes(r) for r in evals], evals, g["policy_acc_switch"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default="data/exploration")
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--rows", nargs="+", default=list(ROWS), choices=list(ROWS))
    ap.add_argument("--episodes", nargs="*", default=["near", "dev"])
    args = ap.parse_args()
    out = Path("results") / "ablation"
    out.mkdir(parents=True, exist_ok=True)
    log = out / "commands.txt"
    head = ["row", "seed", "val acc", "switch acc", "switch NLL"]
    head += [f"acc h={h}" for h in HORIZONS] + ["inverse acc", "fit s"]
    head += [f"{e} successes" for e in args.episodes]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    pooled_head = ["row", "seeds", "switch acc (mean)"] + [f"{e} (pooled)" for e in args.episodes]
    pooled = ["| " + " | ".join(pooled_head) + " |", "|" + "---|" * len(pooled_head)]
    for name in ROWS:  # the asked rows, and every other row already done: the whole table
        asked = set(args.seeds) if name in args.rows else set()
        seeds = sorted(asked | {s for s in range(10) if finished(name, s, args.episodes)})
        done = []
        for seed in seeds:
            cells, evals, switch = row_cells(name, seed, args, log)
            done.append((switch, evals))
            lines.append("| " + " | ".join(cells) + " |")
            (out / "table.md").write_text("\n".join(lines) + "\n")
            print(lines[-1], flush=True)
        if len(done) > 1:  # several training seeds: their trials pooled
            cells = [name, ",".join(map(str, seeds)), f"{sum(d[0] for d in done) / len(done):.3f}"]
            for k in range(len(args.episodes)):
                wins = sum(d[1][k]["successes"] for d in done)
                n = sum(d[1][k]["trials"] for d in done)
                lo, hi = wilson(wins, n)
                cells.append(f"{wins}/{n} [{lo:.2f}, {hi:.2f}]")
            pooled.append("| " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    if len(pooled) > 2:
        text += "\nTraining seeds pooled (Wilson 95 % intervals):\n\n" + "\n".join(pooled) + "\n"
    (out / "table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
