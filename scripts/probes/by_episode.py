"""Where an evaluation's failures fall: successes per episode pooled over runs (seeds), each
episode's failure causes, and its goal nodes' distances from the goal (the evaluator's
diagnosis: ground truth for the report, read by no agent).

    .venv/bin/python scripts/probes/by_episode.py results/nav/px-ours-s{0,1,2}-extended-r19 \
        > results/probes/by_episode-extended-r19.txt

A handful of episodes failed on every seed points at those goals (where the room puts them,
what their view shows), not at trial-to-trial noise; failures spread thinly point at the agent.
Positive control: the same table for the runs' trials with the episode labels shuffled within
each run (``--shuffle``) must spread the failures over the episodes.

It also counts the failures that end in the right place facing the wrong way, and how many
of those end on a blocked move (the homing's turn after a blocked step), and the
failures that end inside the success region without a stop (the robot turned in
place at the goal until the action limit).

``--offsets EPISODES`` (the runs' episode file) also says where the goal nodes more than 0.4 m
off lie on the episodes under half, in the goal's own frame (forward along its heading,
lateral), from the dataset's recorded poses (``--data``):

    .venv/bin/python scripts/probes/by_episode.py results/nav/px-ours-s{0,1,2}-extended-r19 \
        --offsets extended
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig


def load(runs: list[Path], shuffle: bool) -> list[dict]:
    """The trials of every run; ``shuffle``: each run's episode labels permuted (control)."""
    rng = np.random.default_rng(0)
    out = []
    for run in runs:
        trials = json.loads((run / "trials.json").read_text())
        if shuffle:
            names = rng.permutation([t["episode"] for t in trials])
            for t, name in zip(trials, names, strict=True):
                t["episode"] = str(name)
        out.extend(trials)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="evaluation folders (with trials.json)")
    ap.add_argument("--shuffle", action="store_true", help="positive control")
    ap.add_argument("--offsets", help="the runs' episodes file: where the off goal nodes lie")
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    args = ap.parse_args()
    trials = load(args.runs, args.shuffle)
    wins: dict[str, list[int]] = defaultdict(list)
    causes: dict[str, Counter] = defaultdict(Counter)
    nodes: dict[str, list[float]] = defaultdict(list)
    for t in trials:
        ep, d = t["episode"], t["diagnosis"]
        wins[ep].append(int(t["success"]))
        if not t["success"]:
            causes[ep][d["cause"]] += 1
        if d.get("goal_nodes") and t["trial"] == 0:  # one goal attachment per run
            nodes[ep].append(float(np.median([g["m"] for g in d["goal_nodes"]])))
    print(f"{len(trials)} trials in {len(args.runs)} runs" + (" (labels shuffled)" * args.shuffle))
    print(f"{'episode':<8} {'successes':>10} {'goal nodes median m (per run)':<32} failures")
    for ep in sorted(wins):
        w = wins[ep]
        m = " ".join(f"{x:.2f}" for x in nodes[ep])
        why = ", ".join(f"{n} {c}" for c, n in causes[ep].most_common())
        print(f"{ep:<8} {sum(w):>4}/{len(w):<5} {m:<32} {why}")
    rates = sorted((sum(w) / len(w), ep) for ep, w in wins.items())
    worst = [ep for r, ep in rates if r < 0.5]
    rest = [x for ep in wins if ep not in worst for x in wins[ep]]
    lost = sum(len(wins[ep]) - sum(wins[ep]) for ep in worst)
    total = sum(len(w) - sum(w) for w in wins.values())
    print(
        f"episodes under half: {', '.join(worst) or 'none'} ({lost} of {total} failures); "
        f"the others {sum(rest)}/{len(rest)}"
    )
    turned_away(trials)
    if args.offsets:
        offsets(trials, worst, args.offsets, args.data)


def turned_away(trials: list[dict]) -> None:
    """Failures that end in the right place facing the wrong way (within ``success_m`` of the
    goal, more than ``success_deg`` off its heading), and how many of them end on a blocked
    move: the last two poses of the trajectory the same (the homing's last step)."""
    ecfg = EvalConfig()
    away = [
        t for t in trials
        if not t["success"] and t["final_m"] <= ecfg.success_m and t["final_deg"] > ecfg.success_deg
    ]  # fmt: skip
    blocked = sum(t["trajectory"][-1] == t["trajectory"][-2] for t in away)
    print(f"failures in place but facing over {ecfg.success_deg:g} deg off: {len(away)} of "
          f"{len(trials)} trials, {blocked} of them ending on a blocked move")  # fmt: skip
    inside = [
        t for t in trials
        if not t["stopped"] and t["final_m"] <= ecfg.success_m
        and t["final_deg"] <= ecfg.success_deg
    ]  # fmt: skip
    steps = ", ".join(str(t["steps"]) for t in inside) or "none"
    print(f"failures inside the success region without a stop: {len(inside)} of {len(trials)} "
          f"trials, after {steps} actions")  # fmt: skip


def offsets(trials: list[dict], worst: list[str], episodes: str, data: Path) -> None:
    """Where the goal nodes more than 0.4 m off lie, in the goal's frame, on ``worst``."""
    from vaimitate.data.frames import load_catalog
    from vaimitate.navigate.episodes import load_episodes

    pose = np.asarray(load_catalog(data).pose, np.float64)
    goals = {e.name: np.asarray(e.goal, np.float64) for e in load_episodes(episodes)[1]}
    rows = []
    for t in trials:
        if t["episode"] in worst and t["trial"] == 0:
            g = goals[t["episode"]]
            c, s = np.cos(g[2]), np.sin(g[2])
            for n in t["diagnosis"]["goal_nodes"]:
                if n["m"] > 0.4:
                    dx, dy = pose[n["node"], :2] - g[:2]
                    rows.append((dx * c + dy * s, -dx * s + dy * c))
    if not rows:
        print("no goal node more than 0.4 m off on those episodes")
        return
    fwd, lat = np.asarray(rows).T
    print(
        f"goal nodes > 0.4 m off on them: {len(rows)}; forward of the goal (along its heading) "
        f"median {np.median(fwd):+.2f} m, {np.mean(fwd < 0):.2f} of them behind it; lateral "
        f"|offset| median {np.median(np.abs(lat)):.2f} m"
    )


if __name__ == "__main__":
    main()
