"""Comparator probe: which score of (view, goal) tells the success region best, for the stop.

    .venv/bin/python scripts/probes/comparators.py runs/nav-ours-s0/checkpoints/last.ckpt \
        results/nav-dev5/execute_macro_stop_p_1.0_stop_where_view

The run must be a nav run with the stop disabled (``nav.stop_p=1.0``) on dev. Its trajectories
are re-rendered view by view (kinematic motion: the same poses give the same frames), and each
view is scored against the episode's goal view by every comparator:

- ``head_near`` / ``head_reach``: the checkpoint's reachability head on the features it reads
  (φ, or its pixel encoder's; what the agent uses; the trace's own ``goal_p`` is checked
  against it: the positive control for the re-rendering);
- ``cosine``: the cosine of those unit features;
- ``pixel``: normalised cross-correlation of the 42×42 grey views; ``pixel_shift`` its best
  over horizontal shifts (a 15° turn moves the image sideways);
- ``pixel_head`` (with ``--pixel-head CKPT``): a pixel comparator trained by
  scripts/probes/train_pixel_head.py.

Per comparator: AUC of "inside the region" over all views and over the views the graph puts
near the goal (``view_to_goal`` <= 10, the stop's other condition), and the exact stop-rule
success of the best threshold (first view with score >= p and view_to_goal <= hops; the
trajectory before a stop is the stop-less run's, so it is exact). The oracle (stop at the first
view inside) is the ceiling. Pose truth labels the views; no comparator reads it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

from vaimitate.config import EvalConfig
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.reach_stage import view_features
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from common import nav_run, stop_run_parser  # noqa: E402  scripts/probes/common.py
from stop_rule import auc, inside  # noqa: E402  scripts/probes/stop_rule.py


def ncc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a: (N, H, W), b: (H, W) -> (N,) normalised cross-correlation."""
    a = a.reshape(len(a), -1).astype(np.float64)
    b = b.reshape(-1).astype(np.float64)
    a = (a - a.mean(1, keepdims=True)) / (a.std(1, keepdims=True) + 1e-6)
    b = (b - b.mean()) / (b.std() + 1e-6)
    return a @ b / a.shape[1]


def ncc_shift(a: np.ndarray, b: np.ndarray, shift: int = 6) -> np.ndarray:
    """The best ``ncc`` over horizontal shifts of up to ``shift`` pixels (overlap only)."""
    w = a.shape[2]
    best = np.full(len(a), -1.0)
    for s in range(-shift, shift + 1):
        lo, hi = max(0, s), min(w, w + s)
        best = np.maximum(best, ncc(a[:, :, lo:hi], b[:, lo - s : hi - s]))
    return best


def render_run(
    trials: list[dict], eps: dict, env: dict, rgb: bool = False
) -> tuple[list[np.ndarray], dict]:
    """Per trial (V, 42, 42) uint8 views at its trajectory's poses (``rgb``: the camera's
    (V, 84, 84, 3), what a reach.encoder=rgb agent sees); per episode its goal view."""
    view = (lambda x: x) if rgb else to_model_view
    views, goals = [], {}
    with world_from_description(env) as world:
        for name, ep in eps.items():
            goals[name] = view(world.camera.render(*ep.goal)[None])[0]
        for t in trials:
            n = len(t["diagnosis"]["goal_p"])
            poses = t["trajectory"][:n]
            views.append(view(np.stack([world.camera.render(*p) for p in poses])))
    return views, goals


def _costs(trial: dict) -> np.ndarray:
    """(V,) the trace's view_to_goal, inf where no path."""
    return np.array([np.inf if c is None else c for c in trial["diagnosis"]["view_to_goal"]])


def best_rule(trials, goals_pose, scores, hops=(4, 10, 20, np.inf)) -> tuple[int, float, float]:
    """(successes, p, hops) of the best rule 'score >= p and view_to_goal <= hops'."""
    cfg = EvalConfig()
    best = (0, 0.0, 0.0)
    allv = np.concatenate(scores)
    for p in np.unique(np.quantile(allv, np.linspace(0.5, 0.999, 120))):
        for h in hops:
            wins = 0
            for t, s in zip(trials, scores, strict=True):
                ok = inside(t, goals_pose[t["episode"]], cfg)[: len(s)]
                cost = _costs(t)
                stop = np.flatnonzero((s >= p) & (cost[: len(s)] <= h))
                wins += int(len(stop) > 0 and ok[stop[0]])
            if wins > best[0]:
                best = (wins, float(p), float(h))
    return best


def main() -> None:
    ap = stop_run_parser(__doc__)
    ap.add_argument("--pixel-head", type=Path, default=None)
    args = ap.parse_args()
    system = load_system(args.checkpoint)
    heads = system.reach_heads
    eps, goals_pose, trials = nav_run(args.run, args.episodes)
    views, goal_views = render_run(trials, eps, system.env)
    cfg = EvalConfig()
    pairs = list(zip(trials, views, strict=True))
    ins = [inside(t, goals_pose[t["episode"]], cfg)[: len(v)] for t, v in pairs]
    oracle = sum(int(i.any()) for i in ins)
    near_goal = [_costs(t)[: len(v)] <= 10 for t, v in pairs]
    ug = {k: view_features(system, heads, g[None])[0] for k, g in goal_views.items()}
    pixel_head = None
    if args.pixel_head is not None:
        from train_pixel_head import load_pixel_head  # scripts/probes/train_pixel_head.py

        pixel_head = load_pixel_head(args.pixel_head)
    comps: dict[str, list[np.ndarray]] = {k: [] for k in ("head_near", "head_reach", "cosine")}
    comps.update(pixel=[], pixel_shift=[])
    if pixel_head is not None:
        comps["pixel_head"] = []
    trace_err = []
    for t, v in zip(trials, views, strict=True):
        u = view_features(system, heads, v)
        g = np.repeat(ug[t["episode"]][None], len(u), 0)
        with torch.no_grad():
            p = heads.reach(torch.from_numpy(u), torch.from_numpy(g)).softmax(-1).numpy()
        comps["head_near"].append(p[:, 0])
        comps["head_reach"].append(p[:, :2].sum(1))
        trace_err.append(np.abs(p[:, 0] - np.asarray(t["diagnosis"]["goal_p"])[:, 0]))
        comps["cosine"].append(u @ ug[t["episode"]])
        gv = goal_views[t["episode"]]
        comps["pixel"].append(ncc(v, gv))
        comps["pixel_shift"].append(ncc_shift(v, gv))
        if pixel_head is not None:
            comps["pixel_head"].append(pixel_head.score(v, gv))
    print(
        f"{len(trials)} trials, {sum(len(v) for v in views)} views; oracle stop {oracle}; "
        f"re-rendered head vs trace (positive control; poses are stored to 0.1 mm): |dP| median "
        f"{np.median(np.concatenate(trace_err)):.4f}, 99th percentile "
        f"{np.quantile(np.concatenate(trace_err), 0.99):.4f}"
    )
    all_in = np.concatenate(ins)
    sel = np.concatenate(near_goal)
    print(f"{all_in.sum()} views inside; {sel.sum()} views with view_to_goal <= 10")
    print("comparator     AUC(all)  AUC(to_goal<=10)  best-rule successes (p, hops)")
    for name, s in comps.items():
        flat = np.concatenate(s)
        a_all = auc(all_in, flat)
        a_sel = auc(all_in[sel], flat[sel]) if all_in[sel].any() else float("nan")
        wins, p, h = best_rule(trials, goals_pose, s)
        print(f"{name:13s} {a_all:8.3f} {a_sel:17.3f}  {wins:3d}/{len(trials)} ({p:.3f}, {h})")


if __name__ == "__main__":
    main()
