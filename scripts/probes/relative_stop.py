"""Relative-stop probe: would a stop threshold set per goal, from how well the graph matches that
goal at all, stop inside the success region more often than one fixed threshold?

    .venv/bin/python scripts/probes/relative_stop.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/px-dev5/execute_macro_stop_p_1.0

Why: on the stop-disabled dev run the view's P(same place | view, goal) peaked inside the
region in 36 of the 41 trials that reached it (scripts/probes/stop_rule.py), yet the best
fixed threshold gets 32: the level differs by goal (a distinctive goal peaks at 0.45, a
look-alike one scores 0.7 on the way). The agent knows one goal-specific level without any
pose: ``ref``, the best P(same place) of the goal view against its attached graph nodes. The
rule "P >= max(lo, ratio * ref)" is scored exactly as stop_rule.py scores its rules (the run's
trajectories, the first view where the rule holds). Positive control: the oracle (first view
inside) and, with ratio 0, the fixed rules of stop_rule.py (same counts).
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig, NavConfig
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate.nav_build import make_nav_agent
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from common import nav_run, stop_run_parser  # noqa: E402  scripts/probes/common.py
from stop_rule import inside, run_of  # noqa: E402  scripts/probes/stop_rule.py


def goal_refs(checkpoint: Path, eps: dict) -> dict[str, float]:
    """Per episode: the best P(same place) of its goal view against the goal's nodes."""
    system = load_system(checkpoint)
    agent = make_nav_agent(system, checkpoint, NavConfig())
    refs = {}
    with world_from_description(system.env) as world:
        for name, ep in eps.items():
            goal = to_model_view(world.camera.render(*ep.goal)[None])[0]
            agent.reset(goal, np.random.default_rng(0))
            u_goal = np.repeat(agent.u_goal[None], len(agent.goal_nodes), 0)
            refs[name] = float(agent.scorer.near(agent.u[agent.goal_nodes], u_goal).max())
    return refs


def main() -> None:
    ap = stop_run_parser(__doc__)
    args = ap.parse_args()
    eps, goals, trials = nav_run(args.run, args.episodes)
    refs = goal_refs(args.checkpoint, eps)
    print("goal refs:", {k: round(v, 3) for k, v in sorted(refs.items())})
    cfg = EvalConfig()
    oracle = sum(int(inside(t, goals[t["episode"]], cfg).any()) for t in trials)
    print(f"{len(trials)} trials; oracle stop (positive control) {oracle}; never stop 0")
    rows = []
    grid = itertools.product(
        (0.0, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0), (0.2, 0.3, 0.4, 0.5), (1, 2), (10, 20, np.inf)
    )
    for ratio, lo, steps, hops in grid:
        wins = false = 0
        for t in trials:
            d = t["diagnosis"]
            ok = inside(t, goals[t["episode"]], cfg)
            p = np.asarray(d["goal_p"], float)[:, 0]
            cost = np.array([np.inf if c is None else c for c in d["view_to_goal"]], float)
            hold = run_of((p >= max(lo, ratio * refs[t["episode"]])) & (cost <= hops), steps)
            stop = np.flatnonzero(hold[: len(ok)])
            if len(stop):
                wins += int(ok[stop[0]])
                false += int(not ok[stop[0]])
        rows.append((wins, -false, ratio, lo, steps, hops))
    rows.sort(reverse=True)
    print("successes false-stops  ratio   lo  steps  hops")
    for w, f, ratio, lo, steps, hops in rows[:20]:
        print(f"{w:9d} {-f:12d}  {ratio:5.2f} {lo:4.1f} {steps:6d} {hops:5}")
    fixed = max(r for r in rows if r[2] == 0.0)
    print(f"best fixed rule (ratio 0): {fixed[0]} successes, {-fixed[1]} false stops")


if __name__ == "__main__":
    main()
