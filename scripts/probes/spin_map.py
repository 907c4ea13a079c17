"""Where the graph and the map disagree (round 17): for every trial of nav runs, the views where
the metric map puts the located node near the goal's place while the graph's path from it to a
goal node is long. A spin (the agent turns in place between two plans) beside the goal would
show as many such views; a success as few.

    python scripts/probes/spin_map.py runs/px-ours-s0/checkpoints/last.ckpt \\
        results/nav/px-ours-s0-dev-r16-veto --episodes dev

Per trial cause it prints the trials, the share of them with at least ``--views`` such views,
and the median over those trials of the map distance and the graph cost at their last such
view, beside the robot's true distance to the goal there (the report only: no agent reads a
pose). A view counts when the located node is on the goal's part of the map, within
``--near`` metres of the goal's place, and its path cost to the goal is at least ``--cost``.

Positive control: on views whose located node the diagnosis puts within 0.3 m of the robot,
the map distance is compared with the true distance (their median absolute difference).
"""

from __future__ import annotations

import collections

import numpy as np
from common import nav_run, run_map, runs_parser

from vaimitate.navigate.map_home import goal_place


def main() -> None:
    ap = runs_parser()
    ap.add_argument("--near", type=float, default=1.0, help="map distance counted as near (m)")
    ap.add_argument("--cost", type=float, default=50.0, help="path cost counted as long")
    ap.add_argument("--views", type=int, default=3, help="such views for a trial to count")
    args = ap.parse_args()
    pose, part = run_map(ap, args)
    by_cause: dict[str, list[tuple[int, float, float, float]]] = collections.defaultdict(list)
    control = []
    for run, episodes in zip(args.runs, args.episodes, strict=True):
        _, goals, trials = nav_run(run, episodes)
        for t in trials:
            d = t["diagnosis"]
            nodes = [g["node"] for g in d["goal_nodes"]]
            place = goal_place(pose, part, nodes)
            goal = goals[t["episode"]]
            hits, last = 0, (np.nan, np.nan, np.nan)
            for view, (node, cost) in enumerate(zip(d["nodes"], d["to_goal"], strict=True)):
                if node is None or part[node] != part[nodes[0]]:
                    continue
                dist = float(np.hypot(*(pose[node, :2] - place[:2])))
                truth = float(np.hypot(*(np.asarray(t["trajectory"][view][:2]) - goal[:2])))
                err = d["node_error"][view]
                if err is not None and err[0] <= 0.3:
                    control.append(abs(dist - truth))
                long = cost is None or cost >= args.cost
                if dist <= args.near and long:
                    hits += 1
                    last = (dist, np.inf if cost is None else cost, truth)
            by_cause[d["cause"]].append((hits, *last))
    print(f"a view counts: map distance <= {args.near} m and path cost >= {args.cost}")
    print(f"| cause | trials | with >= {args.views} such views | map m | path cost | true m |")
    print("|---|---|---|---|---|---|")
    for cause, rows in sorted(by_cause.items()):
        sel = [r for r in rows if r[0] >= args.views]
        med = [np.median([r[i] for r in sel]) if sel else np.nan for i in (1, 2, 3)]
        print(f"| {cause} | {len(rows)} | {len(sel)} | {med[0]:.2f} | {med[1]:.0f} | "
              f"{med[2]:.2f} |")  # fmt: skip
    print(f"positive control: |map - true| median {np.median(control):.3f} m "
          f"over {len(control)} views located within 0.3 m")  # fmt: skip


if __name__ == "__main__":
    main()
