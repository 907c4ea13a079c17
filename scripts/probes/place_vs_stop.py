"""Where the closed loop's misses come from: the goal's place on the map, or getting there?

    .venv/bin/python scripts/probes/place_vs_stop.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/nav/px-ours-s0-default results/nav/px-ours-s0-extended
    .venv/bin/python scripts/probes/place_vs_stop.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/nav/px-ours-s0-default --control     # the positive control

Reads `vaimitate evaluate --agent nav` runs of one checkpoint (``trials.json`` and
``summary.json``, from ``--out``), rebuilds each trial's goal place from its goal nodes
(``diagnosis.goal_nodes``) and the checkpoint's metric map by the agent's rule (the median of the
goal nodes on the best one's part of the map), takes it into the room by a rigid fit of the map
part to its frames' recorded poses (diagnosis only), and splits every trial by outcome:
- ``place m``: the place's distance from the goal;
- ``end to place m``: where the robot ended against the place (what homing and the stop add);
- the share of trials whose place is over 0.5 m (the success region) or 0.3 m off, and where
  the place and the end lie along and across the goal's heading.

Positive control (``--control``): the goal put at the recorded pose of each trial's best goal
node, and the place that node's own, so the place error is the map's own error at one frame
after the rigid fit (a median of about 0.05 m).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from common import in_frame, map_fits, probe_agent  # scripts/probes/common.py

from vaimitate.navigate.nav.goal import goal_place


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("runs", type=Path, nargs="+")
    ap.add_argument("--control", action="store_true", help="positive control")
    args = ap.parse_args()
    _, agent, _, _, truth = probe_agent(args.checkpoint)
    pose, part = agent.metric_map
    fits = map_fits(pose, part, truth, least=1)
    for run in args.runs:
        goals = {e["name"]: np.asarray(e["goal"]) for e in
                 json.loads((run / "summary.json").read_text())["episodes"]}  # fmt: skip
        rows: dict[bool, list[tuple[float, float]]] = {True: [], False: []}
        axes: dict[bool, list[tuple[float, ...]]] = {True: [], False: []}
        for t in json.loads((run / "trials.json").read_text()):
            if not t["diagnosis"].get("goal_nodes"):
                continue  # another agent's trial: only the nav agent attaches goal nodes
            nodes = [g["node"] for g in t["diagnosis"]["goal_nodes"]]
            goal = truth[nodes[0]] if args.control else goals[t["episode"]]
            r, me, mt = fits[part[nodes[0]]]
            own = nodes[:1] if args.control else nodes  # the control: the best node alone
            xy = r @ (goal_place(pose, part, own)[:2] - me) + mt
            end = np.asarray(t["trajectory"][-1][:2])
            rows[t["success"]].append((np.hypot(*(xy - goal[:2])), np.hypot(*(end - xy))))
            place, ended = in_frame(np.array([[*xy, 0.0], [*end, 0.0]]), goal)[:, :2]
            axes[t["success"]].append((*place, *(ended - place)))  # in the goal's frame
        print(f"{run}{' (control)' if args.control else ''}:")
        for ok, label in ((True, "successes"), (False, "failures")):
            a = np.asarray(rows[ok]).reshape(-1, 2)
            if len(a):
                off5, off3 = int(np.sum(a[:, 0] > 0.5)), int(np.sum(a[:, 0] > 0.3))
                print(f"  {label:<10} {len(a):4d}: place m median {np.median(a[:, 0]):.2f}, "
                      f"> 0.5 m {off5}, > 0.3 m {off3}; "
                      f"end to place m median {np.median(a[:, 1]):.2f}")  # fmt: skip
                b = np.asarray(axes[ok])
                along, across = np.median(b[:, 0]), np.median(np.abs(b[:, 1]))
                print(f"  {'':<10}       place off along the goal's heading (+ ahead) median "
                      f"{along:+.2f}, across |median| {across:.2f}; "
                      f"behind by > 0.2 m {int(np.sum(b[:, 0] < -0.2))}, "
                      f"ahead by > 0.2 m {int(np.sum(b[:, 0] > 0.2))}")  # fmt: skip
                along, across = np.median(b[:, 2]), np.median(np.abs(b[:, 3]))
                print(f"  {'':<10}       end off the place along the goal's heading median "
                      f"{along:+.2f}, across |median| {across:.2f}; "
                      f"short by > 0.1 m {int(np.sum(b[:, 2] < -0.1))}, "
                      f"past by > 0.1 m {int(np.sum(b[:, 2] > 0.1))}")  # fmt: skip


if __name__ == "__main__":
    main()
