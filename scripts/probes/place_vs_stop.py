"""Where the closed loop's misses come from: the goal's place on the map, or getting there?

    .venv/bin/python scripts/probes/place_vs_stop.py runs/px-ours-s0/checkpoints/last.ckpt \
        results/nav18/home-s0-dev results/nav21/hedge-s0-dev --rule median centre \
        --place-m 0 0.8

Round 21 found the goal-place probes (scripts/probes/goal_place.py, goal_verify.py: random
goals, the place against the goal) and the closed loop disagree: rules that put the place
inside the success region more often lost trials. This probe reads evaluation runs
(``trials.json`` and ``summary.json``), rebuilds each run's goal place from its trials'
goal nodes (``diagnosis.goal_nodes``) and the checkpoint's metric map with the run's rule
(``--rule``, ``--place-m``: the ``nav.goal_place`` and ``nav.goal_place_m`` it ran with),
takes it into the room by a rigid fit of the map part to its frames' recorded poses
(diagnosis only), and splits every trial by outcome:
- ``place m``: the place's distance from the goal;
- ``end to place m``: where the robot ended against the place (what homing and the stop add);
- the share of trials whose place is over 0.5 m (the success region) or 0.3 m off.
Positive control (``--control``): the goal put at the recorded pose of each trial's best goal
node, and the place that node's own (the rule's radius shrunk to nothing), so the place error
is the map's own error at one frame after the rigid fit (a median of about 0.06 m, round 8).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from vaimitate.navigate.map_home import goal_place

sys.path.insert(0, str(Path(__file__).parent))
from common import in_frame  # noqa: E402
from goal_nodes import probe_agent  # noqa: E402
from goal_place import map_fits  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("runs", type=Path, nargs="+")
    ap.add_argument("--rule", nargs="+", default=["median"])
    ap.add_argument("--place-m", type=float, nargs="+", default=[0.0])
    ap.add_argument("--control", action="store_true", help="positive control")
    args = ap.parse_args()
    rules = args.rule * len(args.runs) if len(args.rule) == 1 else args.rule
    radii = args.place_m * len(args.runs) if len(args.place_m) == 1 else args.place_m
    _, agent, _, _, truth = probe_agent(args.checkpoint)
    pose, part = agent.map_pose, agent.map_part
    fits = map_fits(pose, part, truth, least=1)
    for run, rule, radius in zip(args.runs, rules, radii, strict=True):
        goals = {e["name"]: np.asarray(e["goal"]) for e in
                 json.loads((run / "summary.json").read_text())["episodes"]}  # fmt: skip
        rows: dict[bool, list[tuple[float, float]]] = {True: [], False: []}
        axes: dict[bool, list[tuple[float, ...]]] = {True: [], False: []}
        for t in json.loads((run / "trials.json").read_text()):
            nodes = [g["node"] for g in t["diagnosis"]["goal_nodes"]]
            goal = truth[nodes[0]] if args.control else goals[t["episode"]]
            r, me, mt = fits[part[nodes[0]]]
            near = 1e-9 if args.control else radius  # the control: the best node alone
            xy = r @ (goal_place(pose, part, nodes, near, rule)[:2] - me) + mt
            end = np.asarray(t["trajectory"][-1][:2])
            rows[t["success"]].append((np.hypot(*(xy - goal[:2])), np.hypot(*(end - xy))))
            place, ended = in_frame(np.array([[*xy, 0.0], [*end, 0.0]]), goal)[:, :2]
            axes[t["success"]].append((*place, *(ended - place)))  # in the goal's frame
        print(f"{run} (rule {rule}, place_m {radius}{', control' if args.control else ''}):")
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
