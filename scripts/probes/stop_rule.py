"""Stop-rule probe: which stop rule a nav run's own trajectories would have succeeded with.

    .venv/bin/python scripts/probes/stop_rule.py results/nav-dev-sweep/execute_macro_stop_p_1.0

Run the agent once with the stop disabled (``--set nav.stop_p=1.0``) on dev; every trial's
diagnosis then holds, per view, the agent's goal scores (P(same place), P(reachable)) and its
located node's path cost to the goal, and the trajectory says whether the view was in the
success region (pose truth: this is for the choice, never for the agent). A rule stops at the
first view where it held on ``steps`` views in a row; it succeeds when that view is inside the
region. The trajectory after a stop is the one the run took, so a rule is scored exactly
(before a rule's stop the agent acts as the stop-less run did). The positive control is the
oracle rule "stop at the first view inside" (its count is the ceiling: the trials that reached
the region), and the negative control a rule that never stops (0).
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig
from vaimitate.navigate.diagnosis import pose_error


def inside(trial: dict, goal: np.ndarray, cfg: EvalConfig) -> np.ndarray:
    m, deg = pose_error(np.asarray(trial["trajectory"], np.float64), goal)
    return (m <= cfg.success_m) & (deg <= cfg.success_deg)


def outcome(hold: np.ndarray, ok: np.ndarray) -> tuple[int, int]:
    """(success, false stop) of a trial stopped at its first view where ``hold`` is True:
    (1, 0) when that view is inside (``ok``), (0, 1) when it is not, (0, 0) if it never stops."""
    stop = np.flatnonzero(hold[: len(ok)])
    if not len(stop):
        return 0, 0
    return (1, 0) if ok[stop[0]] else (0, 1)


def score(trials: list[dict], goals: dict, rule, where: str = "to_goal") -> tuple[int, int]:
    """(successes, false stops) of ``rule(goal_p, to_goal) -> (V,) bool`` with its run length."""
    cfg = EvalConfig()
    wins = false = 0
    for t in trials:
        d = t["diagnosis"]
        ok = inside(t, goals[t["episode"]], cfg)
        hold = rule(
            np.asarray(d["goal_p"], float),
            np.array([np.inf if c is None else c for c in d[where]], float),
        )
        w, f = outcome(hold, ok)
        wins, false = wins + w, false + f
    return wins, false


def auc(positive: np.ndarray, score: np.ndarray) -> float:
    """Area under the ROC curve (ties count half): P(score of a positive > a negative's)."""
    rank = np.argsort(np.argsort(score, kind="stable")).astype(float) + 1
    for v in np.unique(score):  # midranks for ties
        rank[score == v] = rank[score == v].mean()
    n1 = positive.sum()
    return float((rank[positive].sum() - n1 * (n1 + 1) / 2) / (n1 * (len(score) - n1)))


def run_of(mask: np.ndarray, steps: int) -> np.ndarray:
    """True where ``mask`` held on this view and the ``steps - 1`` before it."""
    out = mask.copy()
    for k in range(1, steps):
        out[k:] &= mask[:-k]
        out[:k] = False
    return out


def peak_rule(p: float, drop: float, wait: int, which: int = 0, hops: float = np.inf):
    """A causal peak stop: armed at the first view scoring >= ``p`` (within ``hops``), it
    stops at the first later view whose score fell more than ``drop`` below the best since
    arming (the peak was one action back), or ``wait`` views after arming, whichever is first.
    Why: the score peaks inside the region in most reached trials, but its level differs by
    goal, so a fixed threshold stops on the way up."""

    def rule(gp: np.ndarray, tg: np.ndarray) -> np.ndarray:
        s = gp[:, which]
        out = np.zeros(len(s), bool)
        armed = np.flatnonzero((s >= p) & (tg <= hops))
        if not len(armed):
            return out
        a = int(armed[0])
        best = s[a]
        for t in range(a + 1, min(len(s), a + wait + 1)):
            if s[t] < best - drop:
                out[t] = True
                return out
            best = max(best, s[t])
        if a + wait < len(s):  # a trial that ended first timed out
            out[a + wait] = True
        return out

    return rule


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="an evaluate --out folder, run with nav.stop_p=1.0")
    ap.add_argument("--episodes", default="dev")
    args = ap.parse_args()
    from vaimitate.navigate.episodes import load_episodes

    _, eps = load_episodes(args.episodes)
    goals = {e.name: np.asarray(e.goal, np.float64) for e in eps}
    trials = json.loads((args.run / "trials.json").read_text())
    cfg = EvalConfig()
    oracle = sum(int(inside(t, goals[t["episode"]], cfg).any()) for t in trials)
    print(f"{len(trials)} trials; oracle stop (positive control) {oracle}; never stop 0")
    views = [
        (inside(t, goals[t["episode"]], cfg), np.asarray(t["diagnosis"]["goal_p"], float))
        for t in trials
    ]
    ins = np.concatenate([v[0][: len(v[1])] for v in views])
    gp = np.concatenate([v[1][: len(v[0])] for v in views])
    cost = np.concatenate(
        [
            np.array([np.inf if c is None else c for c in t["diagnosis"]["to_goal"]])[: len(v[0])]
            for t, v in zip(trials, views, strict=True)
        ]
    )
    print(
        f"located node's cost to the goal at the views inside: median {np.median(cost[ins]):.1f}, "
        f"{np.mean(cost[ins] > 40):.0%} over 40, {np.mean(cost[ins] <= 10):.0%} within 10"
    )
    print(
        f"{len(ins)} views, {ins.sum()} inside the region; AUC of inside against the goal "
        f"score: P(same place) {auc(ins, gp[:, 0]):.3f}, P(reachable) {auc(ins, gp[:, 1]):.3f}"
    )
    # a threshold on the score can stop inside only where the view scored higher inside the
    # region than anywhere on the way to it
    ahead = 0
    for t in trials:
        ok = inside(t, goals[t["episode"]], cfg)
        gp = np.asarray(t["diagnosis"]["goal_p"], float)[: len(ok), 0]
        ok = ok[: len(gp)]
        if ok.any():
            first = int(np.flatnonzero(ok)[0])
            ahead += int(gp[:first].max(initial=0.0) >= gp[ok].max())
    print(f"reached trials whose P(same place) peaked on the way, not inside: {ahead} of {oracle}")
    rows = []
    wheres = ["to_goal"] + (["view_to_goal"] if "view_to_goal" in trials[0]["diagnosis"] else [])
    for where, which, p, steps, hops in itertools.product(
        wheres, (0, 1), (0.2, 0.3, 0.4, 0.5, 0.6, 0.7), (1, 2, 3), (4, 10, 20, 40, np.inf)
    ):

        def rule(gp, tg, which=which, p=p, steps=steps, hops=hops):
            return run_of((gp[:, which] >= p) & (tg <= hops), steps)

        w, f = score(trials, goals, rule, where)
        rows.append((w, -f, ("near", "reach")[which], p, steps, hops, f, where))
    rows.sort(key=lambda r: r[:2], reverse=True)
    print("successes false-stops  score    p  steps  hops  where")
    for w, _, name, p, steps, hops, f, where in rows[:25]:
        print(f"{w:9d} {f:12d}  {name:5s} {p:4.1f} {steps:6d} {hops:5}  {where}")
    peaks = []
    for p, drop, wait, hops in itertools.product(
        (0.3, 0.4, 0.5, 0.6), (0.0, 0.05, 0.1, 0.2), (3, 6, 10, 20), (10, np.inf)
    ):
        w, f = score(trials, goals, peak_rule(p, drop, wait, hops=hops), "view_to_goal")
        peaks.append((w, -f, p, drop, wait, hops, f))
    peaks.sort(key=lambda r: r[:2], reverse=True)
    print("peak rules (near, view_to_goal): successes false-stops  p  drop  wait  hops")
    for w, _, p, drop, wait, hops, f in peaks[:15]:
        print(f"{w:9d} {f:12d}  {p:4.1f} {drop:5.2f} {wait:5d} {hops:5}")
    today = score(trials, goals, lambda gp, tg: run_of((gp[:, 0] >= 0.4) & (tg <= 4), 2))
    print(
        f"the old rule (near >= 0.4 on 2 views, node <= 4): {today[0]} successes, "
        f"{today[1]} false stops"
    )


if __name__ == "__main__":
    main()
