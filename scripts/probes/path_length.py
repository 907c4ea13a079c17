"""Plan-length probe: how many actions the nav graph's cheapest path needs, against the optimum.

    .venv/bin/python scripts/probes/path_length.py runs/nav-ours-s0/checkpoints/last.ckpt \
        --data data/exploration --episodes dev

For every episode it takes the recorded frames nearest the start pose and those inside a tight
region of the goal pose (pose truth: this isolates planning from localisation, for diagnosis
only), plans on the agent's own graph (its cached closures) and prints the path's recorded
actions, its closures, and the same path with turns that cancel removed (``compress``: left
then right is nothing, a no-op is nothing), beside the episode's shortest path. The positive
control plans on the truth's closures (every pair within 0.3 m and 20 degrees).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from vaimitate.config import NavConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.navigate.episodes import load_episodes
from vaimitate.navigate.graph import build_graph
from vaimitate.navigate.macros import compress
from vaimitate.navigate.memory import SAME_PLACE, TopoMemory
from vaimitate.navigate.nav_build import node_features
from vaimitate.navigate.scores import SCORES


def path_actions(graph: TopoMemory, nodes: list[int]) -> tuple[list[int], int]:
    acts, closures = [], 0
    for a, b in zip(nodes[:-1], nodes[1:], strict=False):
        lo, hi = graph.cost.indptr[a], graph.cost.indptr[a + 1]
        e = lo + int(np.flatnonzero(graph.cost.indices[lo:hi] == b)[0])
        if graph.label[e] == SAME_PLACE:
            closures += int(abs(a - b) > 1)
        else:
            acts.append(int(graph.label[e]))
    return acts, closures


def report(name: str, graph: TopoMemory, cat, episodes) -> None:
    rows = []
    for ep in episodes:
        m, deg = pose_error(cat.pose, np.asarray(ep.goal, np.float32))
        goals = np.flatnonzero((m < 0.3) & (deg < 20))
        m, deg = pose_error(cat.pose, np.asarray(ep.start, np.float32))
        start = int(np.argmin(m + deg / 100))
        to_goal = graph.cost_to(goals)
        if np.isinf(to_goal[start]):
            print(f"{name} {ep.name}: no path")
            continue
        _, nodes = graph.walk(start, to_goal, 1000)
        acts, closures = path_actions(graph, nodes)
        rows.append((ep.path, len(acts), len(compress(acts)), closures))
        print(
            f"{name} {ep.name}: shortest {ep.path:3d}  recorded {len(acts):4d}  "
            f"compressed {len(compress(acts)):4d}  closures {closures:3d}"
        )
    r = np.asarray(rows, float)
    print(
        f"{name} mean: shortest {r[:, 0].mean():.1f} recorded {r[:, 1].mean():.1f} "
        f"compressed {r[:, 2].mean():.1f} closures {r[:, 3].mean():.1f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    ap.add_argument("--episodes", default="dev")
    args = ap.parse_args()
    system = load_system(args.checkpoint)
    cat = load_catalog(args.data)
    _, u = node_features(system, args.checkpoint, args.data, cat)
    cfg = NavConfig()
    graph = build_graph(SCORES[cfg.score](system, system.reach_heads), u, cat, args.data, cfg)
    _, episodes = load_episodes(args.episodes)
    report("agent", graph, cat, episodes)
    # positive control: closures from the truth, a sample of frames' near pairs
    rng = np.random.default_rng(0)
    pick = rng.choice(len(u), 20000, replace=False)
    pairs = []
    for i in pick:
        m, deg = pose_error(cat.pose, cat.pose[i])
        j = np.flatnonzero((m < 0.3) & (deg < 20) & (np.abs(np.arange(len(u)) - i) > 10))
        pairs += [(min(i, k), max(i, k)) for k in j[:5]]
    truth = TopoMemory.build(u, cat.action, np.unique(np.asarray(pairs), axis=0), cfg.closure_cost)
    report("truth", truth, cat, episodes)


if __name__ == "__main__":
    main()
