"""Submap probe: does the view look more like the recorded frames *inside* the goal's region
than like those just outside it? A relative stop check on the agent's own odometry.

    .venv/bin/python scripts/probes/submap_stop.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/px-dev6/stop_p_1.0

Rounds 4 and 5 found the early stops are views 0.5–1 m from the goal that the reach head
scores as "the same place" as the goal view: one absolute score cannot tell 0.3 m from 0.7 m.
But the agent holds, around each node its goal is attached to, a strip of recorded frames whose
poses *relative to that node* it knows from its own actions (learn/odometry.py: a segment's
integrated actions; no recorded pose is read). So it can ask a relative question: among the
frames of that strip, are the ones that best match the view inside the region around the
goal's own best match, or outside it?

- Submap of a goal node g: the frames of g's segment within ``--span`` actions, each with its
  odometric pose in g's frame. The goal's pose in it: the pose of its best-matching frame
  (P(same place) of the goal view).
- Per view: ``in`` = the best P(same place) over the submap frames within ``--in-m`` and
  ``--in-deg`` of that pose, ``out`` = the best over the frames ``--out-m`` to 2 m from it;
  both maximised over the goal nodes' submaps. The score is ``in - out``.
- Per view, too: the estimated offset, the distance from the goal's pose of the view's own
  best-matching submap frame.

Reported: the AUC of "inside the region" among the views with P(same place) >= 0.3 (where the
stop decides) for P itself, ``in - out`` and the estimated offset; and the agent's stop rule
gated by ``in - out >= margin``, scored exactly (stop_rule.py). Positive controls: the ungated
rule reproduces the run's count; the submaps' odometric poses match the recorded ones. The
oracle (stop at the first view inside) is the ceiling. Pose truth labels the views only.
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.odometry import catalog_odometry
from vaimitate.learn.reach_stage import reads_rgb, view_features
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.navigate.nav_build import node_features
from vaimitate.navigate.scores import HeadScore

sys.path.insert(0, str(Path(__file__).parent))
from common import in_frame, nav_run, stop_run_parser  # noqa: E402  scripts/probes/common.py
from comparators import render_run  # noqa: E402  scripts/probes/comparators.py
from stop_rule import auc, inside, outcome  # noqa: E402  scripts/probes/stop_rule.py


def submaps(cat, odo: np.ndarray, nodes: list[int], span: int) -> list[tuple]:
    """Per goal node: (K,) frames of its segment within ``span`` actions, (K, 3) their
    odometric poses in the node's frame."""
    out = []
    for g in nodes:
        lo, hi = max(0, g - span), min(len(cat.segment), g + span + 1)
        idx = np.arange(lo, hi)
        idx = idx[cat.segment[idx] == cat.segment[g]]
        out.append((idx, in_frame(odo[idx], odo[g])))
    return out


def strips(near, maps: list[tuple], frames_u: np.ndarray, ug: np.ndarray, args) -> list[tuple]:
    """Per submap, once per episode: (K,) its frames, (K,) their distance (m) from the goal's
    place in it (the pose of the goal view's best-matching frame), and the (K,) masks of the
    frames inside (``--in-m``, ``--in-deg``) and outside (``--out-m`` to 2 m) that place."""
    out = []
    for idx, pose in maps:
        s_goal = near(frames_u[idx], np.repeat(ug[None], len(idx), 0))
        m, deg = pose_error(pose, pose[int(np.argmax(s_goal))])
        out.append((idx, m, (m <= args.in_m) & (deg <= args.in_deg), (m >= args.out_m) & (m <= 2)))
    return out


def gate_scores(near, strips_: list[tuple], frames_u: np.ndarray, u: np.ndarray) -> tuple:
    """The views' (V, D) unit features -> (V,) in, out and the estimated offset (m)."""
    best_in = np.full(len(u), 0.0)
    best_out = np.full(len(u), 0.0)
    est = np.full(len(u), np.inf)
    best_any = np.full(len(u), -1.0)
    rows = np.arange(len(u))
    for idx, m, ins, outs in strips_:
        s = near(np.repeat(u, len(idx), 0), np.tile(frames_u[idx], (len(u), 1)))
        s = s.reshape(len(u), len(idx))
        if ins.any():
            best_in = np.maximum(best_in, s[:, ins].max(1))
        if outs.any():
            best_out = np.maximum(best_out, s[:, outs].max(1))
        top = s.argmax(1)
        better = s[rows, top] > best_any
        best_any = np.where(better, s[rows, top], best_any)
        est = np.where(better, m[top], est)
    return best_in, best_out, est


def main() -> None:
    ap = stop_run_parser(__doc__)
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    ap.add_argument("--span", type=int, default=30)
    ap.add_argument("--in-m", type=float, default=0.35)
    ap.add_argument("--in-deg", type=float, default=30.0)
    ap.add_argument("--out-m", type=float, default=0.6)
    ap.add_argument("--min-p", type=float, default=0.2, help="views scored (others never stop)")
    args = ap.parse_args()
    system = load_system(args.checkpoint)
    cat = load_catalog(args.data)
    odo = catalog_odometry(cat)
    _, frames_u = node_features(system, args.checkpoint, args.data, cat)
    scorer = HeadScore(system, system.reach_heads)
    eps, goals_pose, trials = nav_run(args.run, args.episodes)
    views, goal_views = render_run(trials, eps, system.env, reads_rgb(system.reach_heads))
    cfg = EvalConfig()
    rec = cat.pose.astype(np.float64)
    rows: list[dict] = []
    strips_of: dict[str, list] = {}
    odo_err = []
    for t, v in zip(trials, views, strict=True):
        name = t["episode"]
        if name not in strips_of:  # the goal's nodes and strips are the episode's, not a trial's
            nodes = [g["node"] for g in t["diagnosis"]["goal_nodes"]]
            maps = submaps(cat, odo, nodes, args.span)
            for (idx, pose), g in zip(maps, nodes, strict=True):
                odo_err.append(np.abs(in_frame(rec[idx], rec[g])[:, :2] - pose[:, :2]).max())
            ug = view_features(system, system.reach_heads, goal_views[name][None])[0]
            strips_of[name] = strips(scorer.near, maps, frames_u, ug, args)
        d = t["diagnosis"]
        gp = np.asarray(d["goal_p"], float)[: len(v), 0]
        tg = np.array([np.inf if c is None else c for c in d["view_to_goal"]], float)[: len(v)]
        ok = inside(t, goals_pose[name], cfg)[: len(v)]
        sel = np.flatnonzero(gp >= args.min_p)
        b_in = np.zeros(len(v))
        b_out = np.ones(len(v))
        est = np.full(len(v), np.inf)
        if len(sel):
            u = view_features(system, system.reach_heads, v[sel])
            gated = gate_scores(scorer.near, strips_of[name], frames_u, u)
            b_in[sel], b_out[sel], est[sel] = gated
        rows.append(dict(t=t, gp=gp, tg=tg, ok=ok, b_in=b_in, b_out=b_out, est=est))
    print(
        f"{len(trials)} trials; submaps' odometry vs recorded poses (positive control): max "
        f"error {max(odo_err):.2e} m over {len(odo_err)} submaps"
    )
    gp = np.concatenate([r["gp"] for r in rows])
    ok = np.concatenate([r["ok"] for r in rows])
    diff = np.concatenate([r["b_in"] - r["b_out"] for r in rows])
    est = np.concatenate([r["est"] for r in rows])
    sel = gp >= 0.3
    print(
        f"views with P(same place) >= 0.3: {sel.sum()} ({ok[sel].sum()} inside). AUC inside: "
        f"P {auc(ok[sel], gp[sel]):.3f}, in - out {auc(ok[sel], diff[sel]):.3f}, "
        f"-estimated offset {auc(ok[sel], -est[sel]):.3f}"
    )
    oracle = sum(int(inside(r["t"], goals_pose[r["t"]["episode"]], cfg).any()) for r in rows)
    print(f"oracle stop (first view inside): {oracle}")
    out = []
    for p, hops, kind, margin in itertools.product(
        (0.2, 0.3, 0.4, 0.5),
        (10, np.inf),
        ("none", "diff", "est"),
        (-0.2, -0.1, 0.0, 0.1, 0.2, 0.3),
    ):
        if kind == "none" and margin != 0.0:
            continue
        wins = false = 0
        for r in rows:
            hold = (r["gp"] >= p) & (r["tg"] <= hops)
            if kind == "diff":
                hold &= r["b_in"] - r["b_out"] >= margin
            elif kind == "est":
                hold &= r["est"] <= 0.4 + margin
            w, f = outcome(hold, r["ok"])
            wins, false = wins + w, false + f
        out.append((wins, -false, p, hops, kind, margin, false))
    base = next(o for o in out if o[4] == "none" and o[2] == 0.4 and o[3] == 10)
    print(f"the agent's rule (P >= 0.4 within 10 hops), ungated: {base[0]} (positive control)")
    out.sort(key=lambda o: o[:2], reverse=True)
    print("successes false-stops    p   hops  gate  margin")
    for w, _, p, hops, kind, margin, f in out[:20]:
        print(f"{w:9d} {f:12d} {p:4.1f} {hops:6} {kind:5s} {margin:6.2f}")


if __name__ == "__main__":
    main()
