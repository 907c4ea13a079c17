"""Where the map puts the goal at the stop rule's stops (round 16's motivation for
``nav.map_veto_m``): for each trial of a run that ended by the stop rule, the map distance from
the node the agent was located at to the goal's place, beside the robot's true distance then
(the report only), split by the trial's outcome and by whether it homed. "far" counts the
stops the map puts farther than ``--veto`` on the goal's part of the map (inf: another part,
which no veto reads). A stop that homed had its view's best node within ``map_home_max`` of
the goal, so only the stops made at once can be vetoed.

    python scripts/probes/stop_map.py runs/px-ours-s0/checkpoints/last.ckpt \\
        results/nav/px-ours-s0-dev-r15-mc --episodes dev

The located node stands in for the view's best node (which the agent homes from, and which the
trace does not keep), so the figures are an estimate. Positive control: on the stops whose
located node the diagnosis puts within 0.3 m of the robot, the map distance tracks the true
distance (their median difference is printed).
"""

from __future__ import annotations

import collections

import numpy as np
from common import nav_run, run_map, runs_parser

from vaimitate.navigate.map_home import goal_place


def main() -> None:
    ap = runs_parser()
    ap.add_argument("--veto", type=float, default=1.0, help="the distance counted as far")
    args = ap.parse_args()
    pose, part = run_map(ap, args)
    groups: dict[tuple[str, bool], list[float]] = collections.defaultdict(list)
    control = []
    for run, episodes in zip(args.runs, args.episodes, strict=True):
        _, goals, trials = nav_run(run, episodes)
        for t in trials:
            d = t["diagnosis"]
            if d.get("stop_by") != "stop":
                continue
            view, nodes = d["stop_view"], [g["node"] for g in d["goal_nodes"]]
            node = d["nodes"][view]
            place = goal_place(pose, part, nodes)
            same = part[node] == part[nodes[0]]
            dist = float(np.hypot(*(pose[node, :2] - place[:2]))) if same else float("inf")
            groups[(d["cause"], t["steps"] > view)].append(dist)
            err = d["node_error"][view]
            if same and err is not None and err[0] <= 0.3:
                truth = float(
                    np.hypot(*(np.asarray(t["trajectory"][view][:2]) - goals[t["episode"]][:2]))
                )
                control.append(dist - truth)
    print(f"stop-rule stops: the located node's map distance to the goal (m); far > {args.veto}")
    for (cause, homed), dists in sorted(groups.items()):
        a = np.asarray(dists)
        how = "homed" if homed else "stopped at once"
        far = int(((a > args.veto) & np.isfinite(a)).sum())
        print(f"  {cause:24s} {how:16s} n={len(a):3d} far={far:3d}", end="")
        print(f" median={np.median(a):.2f}  {np.round(np.sort(a), 2).tolist()}")
    if control:
        c = np.abs(np.asarray(control))
        print(f"control: located within 0.3 m ({len(c)} stops): |map - true distance|", end="")
        print(f" median {np.median(c):.3f} m, p90 {np.percentile(c, 90):.3f} m")


if __name__ == "__main__":
    main()
