"""The `nav` study's table from its evaluation folders (scripts/nav_study writes them).

    .venv/bin/python scripts/nav_table.py results/nav > results/nav/table.md

One row per folder <run>-<episodes>[-<tag>] (scripts/nav_study's names) or <tag>-s<seed>-<episodes>:
successes with their Wilson 95 % interval, SPL, mean steps of the successful trials, the
graph's loop-closure precision, the share of episodes whose goal was attached to a node
inside the success region, and the failure causes.
Then, per method and episode file, the pooled successes over its seeds.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np

from vaimitate.navigate.trials import CAUSES, wilson


def row(folder: Path) -> dict:
    summary = json.loads((folder / "summary.json").read_text())
    trials = json.loads((folder / "trials.json").read_text())
    r = summary["rows"][0]
    wins = [t["steps"] for t in trials if t["success"]]
    by_episode: dict[str, bool] = {}
    for t in trials:
        ok = t["diagnosis"].get("goal_localised")
        by_episode[t["episode"]] = bool(ok)
    return {
        "name": folder.name,
        "method": r["method"],
        "k": r["successes"],
        "n": r["trials"],
        "spl": r["spl"],
        "steps": float(np.mean(wins)) if wins else None,
        "precision": r.get("closure_precision"),
        "closures": r.get("closures"),
        "goal_ok": float(np.mean(list(by_episode.values()))) if by_episode else None,
        "causes": r.get("causes", {}),
        "seconds": summary.get("seconds"),
    }


def main() -> None:
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "results/nav")
    rows = [
        row(f)
        for f in sorted(root.iterdir())
        if (f / "trials.json").is_file()
        and (f.name.startswith(("nav-", "px-", "rgb-")) or re.search(r"-s\d+-", f.name))
    ]
    head = [
        "Run",
        "Method",
        "Success (95% CI)",
        "SPL",
        "Steps (succ.)",
        "Closure prec.",
        "Goal localised",
        *CAUSES[1:],
        "Eval s",
    ]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        lo, hi = wilson(r["k"], r["n"])
        cells = [
            r["name"],
            r["method"],
            f"{r['k']}/{r['n']} [{lo:.2f}, {hi:.2f}]",
            f"{r['spl']:.3f}",
            f"{r['steps']:.1f}" if r["steps"] is not None else "-",
            f"{r['precision']:.3f} ({r['closures']})" if r["precision"] is not None else "-",
            f"{r['goal_ok']:.2f}" if r["goal_ok"] is not None else "-",
            *(str(r["causes"].get(c, 0)) for c in CAUSES[1:]),
            f"{r['seconds']:.0f}" if r["seconds"] else "-",
        ]
        print("| " + " | ".join(cells) + " |")
    print()
    # pooled over seeds: every run named <prefix>-s<seed>-<rest> (rest: the episode file and
    # any tag, e.g. px-ours-s0-dev-r15-mc), one line per (prefix, rest)
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        m = re.match(r"^(.*)-s(\d+)-(.*)$", r["name"])
        if m:
            groups.setdefault((m.group(1), m.group(3)), []).append(r)
    for (prefix, rest), seeds in sorted(groups.items()):
        k, n = sum(r["k"] for r in seeds), sum(r["n"] for r in seeds)
        lo, hi = wilson(k, n)
        each = ", ".join(f"{r['k']}/{r['n']}" for r in seeds)
        print(
            f"- {seeds[0]['method']} ({prefix}) on {rest}: {k}/{n} [{lo:.2f}, {hi:.2f}], mean "
            f"success {k / n:.3f} over {len(seeds)} seeds ({each})"
        )


if __name__ == "__main__":
    main()
