"""Goal-place probe: where does the metric map put the goal, for each way of reading its nodes?

    .venv/bin/python scripts/probes/goal_place.py runs/px-ours-s0/checkpoints/last.ckpt \
        --n 500 --seed 0 --map-check false --max-closures 50000 > results/probes/goal-place-s0.txt
    .venv/bin/python scripts/probes/goal_place.py runs/px-ours-s0/checkpoints/last.ckpt \
        --n 300 --seed 1 --at-frames --map-check false --max-closures 50000  # positive control

(round 15 ran it on round 14's graph, as above: 50,000 closures, no map check). Round 20 added
the ``mode of best k`` rules and ran it on round 19's graph (the defaults):

    .venv/bin/python scripts/probes/goal_place.py runs/px-ours-s0/checkpoints/last.ckpt \
        --n 300 --seed 0 > results/probes/goal-place-modes-s0.txt

Round 21 added ``box centre within r`` and ``mean within r`` (the hedge between look-alike
places, ``nav.goal_place=centre``) and ran it as ``--n 300 --seed 0`` on seed 0 and ``--n 500
--seed 0`` on seeds 1 and 2 (``results/probes/goal-place-hedge-sN.txt``).

The agent's homing and arrival (navigate/map_home.py) drive to the goal's *place* on the metric
map: today the median position of its goal nodes (those on the best node's part of the map).
In 21 % of goals one of the five nodes lies outside the success region (round 8), and a median
of five with two outliers moves. This probe draws random goal poses in free space (none within
0.5 m of a start or goal of the ``--avoid`` files: no reported episode is read), attaches each
as the agent does (navigate/goal.py), and scores each rule's place against the true goal: the
map part is aligned rigidly to the recorded poses of its frames (Procrustes; diagnosis only,
no agent reads a pose), and the place's distance to the goal position is the error.

Rules (all read only the map and the nodes' order, best first):
- ``median of all`` (today), ``best k`` (k = 1, 2, 3: round 12's ``arrive_goal_k``);
- ``near the best, r``: the median of the nodes the map puts within r metres of the best one;
- ``medoid``: the node with the least summed map distance to the others;
- ``box centre within r`` (round 21): the centre of the box around the nodes within r of the
  best one (``nav.goal_place=centre``), and ``mean within r``, their mean;
- ``mode of best k, h`` (round 20): the densest point of the best k of the 64 candidates,
  weighted by their goal scores (a vote, as the drive's over its fixes).

Positive control (``--at-frames``): goals at recorded frames' poses, whose nodes are the frame
itself and its twins, so every rule should be within the map's own error (median 0.06 m). The
rigid alignment's own residual over the part's frames is printed too.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from vaimitate.config import NavConfig
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.navigate.goal import attach_goal, goal_scores
from vaimitate.navigate.map_home import goal_place
from vaimitate.navigate.trials import wilson
from vaimitate.sim.world import world_from_description

sys.path.insert(0, str(Path(__file__).parent))
from goal_nodes import draw_goals, goal_kind, goal_parser, goal_view, probe_agent  # noqa: E402


def align(est: np.ndarray, true: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """est, true: (N, 2) -> rotation (2, 2), est's mean, true's mean: true ≈ R (est - me) + mt."""
    me, mt = est.mean(0), true.mean(0)
    u, _, vt = np.linalg.svd((est - me).T @ (true - mt))
    d = np.sign(np.linalg.det(u @ vt))  # a rotation, not a reflection
    r = (u @ np.diag([1.0, d]) @ vt).T
    return r, me, mt


def map_fits(pose: np.ndarray, part: np.ndarray, truth: np.ndarray, least: int = 100) -> dict:
    """pose: (F, 3) the map, part: (F,) its parts, truth: (F, 3) recorded poses -> {part: its
    rigid fit into the room (``align``)}, for the parts of at least ``least`` frames."""
    out = {}
    for p in np.unique(part):
        on = np.flatnonzero(part == p)
        if len(on) >= least:
            out[p] = align(pose[on, :2], truth[on, :2])
    return out


def order_counts(order, truth, goal, pose, part, fits, ecfg) -> np.ndarray:
    """order: (K,) candidates best first -> (4,) int: its first node in the success region,
    any of its first 5, all of them, and the median of the first 5 on the map (those on the
    first one's part) more than ``success_m`` from the goal in the room (1 where unfit)."""
    m, deg = pose_error(truth[order[:5]], goal)
    ok = (m <= ecfg.success_m) & (deg <= ecfg.success_deg)
    top = order[:5][part[order[:5]] == part[order[0]]]
    far = True
    if part[order[0]] in fits:
        r, me, mt = fits[part[order[0]]]
        xy = r @ (np.median(pose[top, :2], 0) - me) + mt
        far = bool(np.hypot(*(xy - goal[:2])) > ecfg.success_m)
    return np.array([ok[0], ok.any(), ok.all(), far], int)


def print_counts(label: str, width: int, counts: dict[str, np.ndarray], n: int) -> None:
    """The table of ``order_counts`` summed over n goals, with Wilson intervals."""
    head = ("first in", "any of 5 in", "all 5 in", "place > 0.5 m")
    print(f"{label:<{width}}" + "".join(f"{h:>22}" for h in head))
    for name, row in counts.items():
        cells = [f"{c:4d}/{n} [{wilson(c, n)[0]:.2f}, {wilson(c, n)[1]:.2f}]" for c in row]
        print(f"{name:<{width}}" + "".join(f"{c:>22}" for c in cells))


def rules(pose: np.ndarray, part: np.ndarray, nodes: np.ndarray) -> dict[str, np.ndarray]:
    """pose: (F, 3) map, part: (F,) its parts, nodes: (K,) the goal's nodes on one part, best
    first -> (2,) places."""
    xy = pose[nodes, :2]
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))  # (K, K)
    out = {"median of all (today)": np.median(xy, 0)}
    for k in (1, 2, 3):
        out[f"best {k}"] = np.median(xy[:k], 0)
    for r in (0.2, 0.3, 0.5):
        out[f"near the best, r={r}"] = np.median(xy[d[0] <= r], 0)
    out["medoid"] = xy[int(np.argmin(d.sum(1)))]
    for r in (0.6, 0.8, 1.0, 1.2):  # round 21: the hedge between look-alikes
        out[f"box centre within {r}"] = goal_place(pose, part, list(nodes), r, "centre")[:2]
        out[f"mean within {r}"] = xy[d[0] <= r].mean(0)
    return out


def mode_rules(
    pose: np.ndarray, part: np.ndarray, found: np.ndarray, score: np.ndarray
) -> dict[str, np.ndarray]:
    """found, score: (K,) the goal's candidates and scores, best first -> (2,) places: the
    densest point of the best ``k`` candidates on the best one's part, each weighted by its
    score under a Gaussian of ``h`` metres, and the weighted mean of those within ``h`` of it
    (a vote of many candidates, as the drive votes over its fixes)."""
    on = part[found] == part[found[0]]
    out = {}
    for k in (5, 16, 64):
        f, w = found[on][:k], score[on][:k].astype(np.float64)
        xy = pose[f, :2]
        d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
        for h in (0.15, 0.3):
            win = int(np.argmax(np.exp(-0.5 * (d / h) ** 2) @ w))
            near = d[win] <= h
            out[f"mode of best {k}, h={h}"] = (w[near] @ xy[near]) / w[near].sum()
    return out


def main() -> None:
    ap = goal_parser(__doc__)
    ap.add_argument("--map-check", choices=("true", "false"), default="true")
    ap.add_argument("--max-closures", type=int, default=NavConfig.max_closures)
    args = ap.parse_args()
    check = args.map_check == "true"
    cfg = NavConfig(map_check=check, max_closures=args.max_closures)
    system, agent, _, _, truth = probe_agent(args.checkpoint, cfg)
    sc, u, graph = agent.scorer, agent.u, agent.memory
    pose, part = agent.map_pose, agent.map_part
    fits = map_fits(pose, part, truth)
    for p, (r, me, mt) in fits.items():
        on = np.flatnonzero(part == p)
        if len(on) > len(part) / 2:
            res = np.hypot(*((pose[on, :2] - me) @ r.T + mt - truth[on, :2]).T)
            print(f"map: largest part {len(on)} frames, alignment residual median "
                  f"{np.median(res):.3f} m, p90 {np.quantile(res, 0.9):.3f} m")  # fmt: skip
    errors: dict[str, list[float]] = {}
    skipped = 0
    with world_from_description(system.env) as world:
        goals = draw_goals(world, args, truth)
        for goal in goals:
            ug = goal_view(agent, world, goal)
            nodes = np.asarray(attach_goal(sc, u, graph, ug, cfg))
            nodes = nodes[part[nodes] == part[nodes[0]]]  # as goal_place: the best one's part
            if part[nodes[0]] not in fits:
                skipped += 1
                continue
            r, me, mt = fits[part[nodes[0]]]
            found, score = goal_scores(sc, u, graph, ug, cfg)
            places = {**rules(pose, part, nodes), **mode_rules(pose, part, found, score)}
            for name, xy in places.items():
                world_xy = r @ (xy - me) + mt
                errors.setdefault(name, []).append(float(np.hypot(*(world_xy - goal[:2]))))
    kind = goal_kind(args)
    print(f"{args.checkpoint}: {len(goals)} goals at {kind}, seed {args.seed}, "
          f"map_check={check}, max_closures={args.max_closures}, "
          f"{skipped} on a small part skipped")  # fmt: skip
    print(f"{'rule':<26} {'median m':>9} {'<= 0.2 m':>9} {'<= 0.3 m':>9} {'> 0.5 m':>8}")
    for name, e in errors.items():
        e = np.asarray(e)
        print(f"{name:<26} {np.median(e):9.3f} {np.mean(e <= 0.2):9.3f} {np.mean(e <= 0.3):9.3f} "
              f"{np.mean(e > 0.5):8.3f}")  # fmt: skip


if __name__ == "__main__":
    main()
