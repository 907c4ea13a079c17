"""Two evaluation runs of the same episodes and trials, compared trial by trial.

    .venv/bin/python scripts/paired.py results/nav/px-ours-s0-dev-r15-base \
        results/nav/px-ours-s0-dev-r15-mc [more A B pairs ...]

Trials are matched by (episode, trial); the runs share each trial's seed, so a trial that
differs differs because of the setting. Per pair of runs and pooled: successes of each, the
trials the second saved (failed in A, succeeded in B) and spoiled (the reverse), how many
trajectories are identical, and the exact two-sided sign test (McNemar's) on saved against
spoiled: what a paired count says that two intervals side by side cannot.

The sign test treats trials as independent, but the 5 trials of an episode share its goal,
and a goal the agent cannot place fails every trial. ``--by-episode`` adds the cautious
count: each (run pair, episode) is one unit, won by the run with more successes on it, and
the sign test runs on those units.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from functools import cache
from math import comb
from pathlib import Path


@cache  # compare and --by-episode read the same runs
def trials(run: Path) -> dict[tuple[str, int], dict]:
    return {(t["episode"], t["trial"]): t for t in json.loads((run / "trials.json").read_text())}


def sign_test(saved: int, spoiled: int) -> float:
    """Exact two-sided p of ``saved`` against ``spoiled`` under no effect (each 1/2)."""
    n = saved + spoiled
    if n == 0:
        return 1.0
    tail = sum(comb(n, k) for k in range(min(saved, spoiled) + 1)) / 2**n
    return min(1.0, 2 * tail)


def compare(a: Path, b: Path) -> tuple[int, int, int, int, int, int]:
    """(successes in a, in b, saved, spoiled, identical trajectories, trials)."""
    ta, tb = trials(a), trials(b)
    if ta.keys() != tb.keys():
        raise SystemExit(f"error: {a} and {b} do not hold the same (episode, trial) pairs")
    ka = sum(t["success"] for t in ta.values())
    kb = sum(t["success"] for t in tb.values())
    saved = sum(not ta[k]["success"] and tb[k]["success"] for k in ta)
    spoiled = sum(ta[k]["success"] and not tb[k]["success"] for k in ta)
    same = sum(ta[k]["trajectory"] == tb[k]["trajectory"] for k in ta)
    return ka, kb, saved, spoiled, same, len(ta)


def by_episode(a: Path, b: Path) -> tuple[int, int, int]:
    """(episodes where b has more successes, where a has, ties) of one pair of runs."""
    wins = []
    for run in (a, b):
        count: Counter[str] = Counter()
        for (episode, _), t in trials(run).items():
            count[episode] += t["success"]
        wins.append(count)
    da, db = wins
    episodes = {e for e, _ in trials(a)}
    return (
        sum(db[e] > da[e] for e in episodes),
        sum(da[e] > db[e] for e in episodes),
        sum(da[e] == db[e] for e in episodes),
    )


def main(argv: list[str]) -> None:
    episodes = "--by-episode" in argv
    argv = [a for a in argv if a != "--by-episode"]
    if len(argv) < 2 or len(argv) % 2:
        raise SystemExit("usage: paired.py [--by-episode] RUN_A RUN_B [RUN_A RUN_B ...]")
    missing = [r for r in argv if not (Path(r) / "trials.json").is_file()]
    if missing:  # a run not finished, or a typo: say which, not a traceback
        raise SystemExit(f"paired.py: no trials.json in {missing[0]}")
    total = [0] * 6
    for a, b in zip(argv[::2], argv[1::2], strict=True):
        row = compare(Path(a), Path(b))
        total = [x + y for x, y in zip(total, row, strict=True)]
        print(line(f"{Path(a).name} -> {Path(b).name}", row))
    if len(argv) > 2:
        print(line("pooled", tuple(total)))
    if episodes:
        units = [by_episode(Path(a), Path(b)) for a, b in zip(argv[::2], argv[1::2], strict=True)]
        up, down, tie = (sum(u[i] for u in units) for i in range(3))
        print(
            f"by episode: the second run ahead on {up}, behind on {down}, level on {tie}; "
            f"sign test p = {sign_test(up, down):.3f}"
        )


def line(name: str, row: tuple) -> str:
    ka, kb, saved, spoiled, same, n = row
    return (
        f"{name}: {ka}/{n} -> {kb}/{n} ({kb - ka:+d}), saved {saved}, spoiled {spoiled}, "
        f"sign test p = {sign_test(saved, spoiled):.3f}, {same} of {n} trajectories identical"
    )


if __name__ == "__main__":
    main(sys.argv[1:])
