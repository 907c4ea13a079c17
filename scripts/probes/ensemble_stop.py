"""Ensemble-stop probe: would averaging the goal score of two reach stages' heads (each with its
own pixel encoder) stop inside the success region more often than one stage alone?

    .venv/bin/python scripts/probes/ensemble_stop.py results/px-dev5/execute_macro_stop_p_1.0 \
        runs/px-ours-s0/checkpoints/last.ckpt runs/odo-ours-s0/checkpoints/last.ckpt

The run is a stop-disabled nav run of the first checkpoint. Its views are re-rendered
(comparators.py), scored against the goal view by each checkpoint's heads (P(same place)),
and the best rule "score >= p and view_to_goal <= hops" is found for each score and for
their mean and minimum (each checkpoint reads the views as its heads do: grey 42×42, or RGB
for reach.encoder=rgb; round 6 paired the grey and the RGB stage of one seed), on the run's
own trajectories (stop_rule.py's exact scoring). Positive control:
the first checkpoint's re-rendered scores reproduce the trace's (median |dP| printed).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from vaimitate.config import EvalConfig
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.reach_stage import reads_rgb, view_features
from vaimitate.sim.camera import to_model_view

sys.path.insert(0, str(Path(__file__).parent))
from common import nav_run  # noqa: E402
from comparators import best_rule, render_run  # noqa: E402
from stop_rule import auc, inside  # noqa: E402


def near_scores(ckpt: Path, views: list[np.ndarray], goal_views: dict, trials: list) -> list:
    """The views and goal views are RGB; each checkpoint reads them as its heads do."""
    system = load_system(ckpt)
    heads = system.reach_heads
    seen = (lambda x: x) if reads_rgb(heads) else to_model_view
    ug = {k: view_features(system, heads, seen(g[None]))[0] for k, g in goal_views.items()}
    out = []
    for t, v in zip(trials, views, strict=True):
        u = view_features(system, heads, seen(v))
        g = np.repeat(ug[t["episode"]][None], len(u), 0)
        with torch.no_grad():
            p = heads.reach(torch.from_numpy(u), torch.from_numpy(g)).softmax(-1).numpy()
        out.append(p[:, 0])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("checkpoints", type=Path, nargs="+")
    ap.add_argument("--episodes", default="dev")
    args = ap.parse_args()
    eps, goals, trials = nav_run(args.run, args.episodes)
    env = load_system(args.checkpoints[0]).env
    views, goal_views = render_run(trials, eps, env, rgb=True)
    scores = [near_scores(c, views, goal_views, trials) for c in args.checkpoints]
    err = np.concatenate(
        [
            np.abs(s - np.asarray(t["diagnosis"]["goal_p"])[:, 0])
            for s, t in zip(scores[0], trials, strict=True)
        ]
    )
    print(f"positive control: first checkpoint vs trace, median |dP| {np.median(err):.4f}")
    cfg = EvalConfig()
    ins = np.concatenate(
        [inside(t, goals[t["episode"]], cfg)[: len(v)] for t, v in zip(trials, views, strict=True)]
    )
    oracle = sum(int(inside(t, goals[t["episode"]], cfg).any()) for t in trials)
    print(f"{len(trials)} trials, oracle {oracle}")
    arms = {c.parent.parent.name: s for c, s in zip(args.checkpoints, scores, strict=True)}
    arms["mean"] = [np.mean(x, axis=0) for x in zip(*scores, strict=True)]
    arms["min"] = [np.min(x, axis=0) for x in zip(*scores, strict=True)]
    for name, s in arms.items():
        wins, p, h = best_rule(trials, goals, s)
        print(
            f"{name:14s} AUC {auc(ins, np.concatenate(s)):.3f}  best rule "
            f"{wins}/{len(trials)} (p {p:.3f}, hops {h})"
        )


if __name__ == "__main__":
    main()
