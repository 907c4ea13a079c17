"""Where the early stops of nav runs were: the goal pose in the robot's frame at the stop.

    .venv/bin/python scripts/probes/false_stops.py --episodes default \
        results/nav/px-ours-s0-default results/nav/px-ours-s1-default results/nav/px-ours-s2-default

For every trial whose cause is "stopped early" (ground truth, for the report only): the goal's
offset ahead and to the left of the robot at its stop, and the heading difference. Prints the
median distance, the share over 1 m, and how many stops had the goal 0.5 m or more to a side
with the heading within 30°. Positive control: a trial that stopped inside the region has
offsets inside 0.5 m (``--successes`` prints those instead).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from vaimitate.navigate.episodes import load_episodes


def offsets(trial: dict, goal: np.ndarray) -> tuple[float, float, float]:
    """(ahead m, left m, goal heading - robot heading in degrees) at the trial's last pose."""
    x, y, yaw = trial["trajectory"][-1]
    dx, dy = goal[0] - x, goal[1] - y
    ahead = dx * np.cos(yaw) + dy * np.sin(yaw)
    left = -dx * np.sin(yaw) + dy * np.cos(yaw)
    turn = np.degrees((goal[2] - yaw + np.pi) % (2 * np.pi) - np.pi)
    return float(ahead), float(left), float(turn)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path, nargs="+", help="evaluate --out folders of one episode file")
    ap.add_argument("--episodes", default="default")
    ap.add_argument("--successes", action="store_true", help="the positive control")
    args = ap.parse_args()
    _, eps = load_episodes(args.episodes)
    goals = {e.name: np.asarray(e.goal, np.float64) for e in eps}
    want = "success" if args.successes else "stopped early"
    rows = [
        offsets(t, goals[t["episode"]])
        for run in args.runs
        for t in json.loads((run / "trials.json").read_text())
        if t["diagnosis"]["cause"] == want
    ]
    if not rows:
        print(f"no '{want}' trials")
        return
    a = np.array(rows)
    dist = np.hypot(a[:, 0], a[:, 1])
    beside = (np.abs(a[:, 1]) >= 0.5) & (np.abs(a[:, 2]) <= 30)
    for ahead, left, turn in rows:
        print(f"ahead {ahead:+.2f} m  left {left:+.2f} m  heading {turn:+.0f}°")
    print(
        f"{len(rows)} '{want}' trials: median distance {np.median(dist):.2f} m, "
        f"{np.mean(dist > 1):.0%} over 1 m; goal 0.5 m+ to a side with the heading within 30°: "
        f"{int(beside.sum())} of {len(rows)}; max |heading| {np.abs(a[:, 2]).max():.0f}°"
    )


if __name__ == "__main__":
    main()
