"""Spin probe: how many failed trials of an evaluation turned in place, and how far off the
agent's located node was meanwhile.

    .venv/bin/python scripts/probes/spins.py results/nav-dev5/execute_replay

For each trial of ``trials.json``: its longest run of actions without moving 1 cm (the
``spun in place`` rule of trials.py, from the trajectory) and, from its diagnosis, the mean
error of the located node and whether it followed a closure more than 1 m off. Prints the
failed trials, those with a run of ``SPIN_STEPS`` or more, the median located-node error of the
failed ones, the trials that followed a closure over 1 m, and how far apart the followed wrong
closures were. The controls: a trajectory that
never moves counts as one long run, one that moves at every step as none (checked first).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from vaimitate.navigate.trials import SPIN_STEPS, longest_still


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="an evaluate --out folder")
    args = ap.parse_args()
    assert longest_still([[0, 0, 0]] * 60) == 59  # never moves: one run
    assert longest_still([[0.1 * k, 0, 0] for k in range(60)]) == 0  # moves every step
    trials = json.loads((args.run / "trials.json").read_text())
    failed = [t for t in trials if not t["success"]]
    spun = [t for t in failed if longest_still(t["trajectory"]) >= SPIN_STEPS]
    errors = [t["diagnosis"].get("node_error_mean_m") for t in failed]
    errors = [e for e in errors if e is not None]
    far = [t for t in trials if any(w["m"] > 1.0 for w in t["diagnosis"].get("wrong_edges", []))]
    print(
        f"{len(trials)} trials, {len(failed)} failed; {len(spun)} of the failed had a run of "
        f">= {SPIN_STEPS} actions without moving 1 cm"
    )
    if errors:
        print(f"median located-node error of the failed trials: {np.median(errors):.3f} m")
    print(f"{len(far)} trials followed a closure more than 1 m off")
    followed = [w["m"] for t in trials for w in t["diagnosis"].get("wrong_edges", [])]
    if followed:
        near = sum(m <= 1.0 for m in followed)
        print(
            f"followed wrong closures (over 0.5 m or 45 deg): {len(followed)}, {near} of them "
            f"at most 1 m apart (median {np.median(followed):.2f} m)"
        )


if __name__ == "__main__":
    main()
