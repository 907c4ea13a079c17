"""Goal-localisation probe: how often do the goal's nodes lie in the success region, for each
way of scoring the candidates and of choosing among them?

    .venv/bin/python scripts/probes/goal_nodes.py runs/px-ours-s0/checkpoints/last.ckpt \
        --n 500 --seed 0 > results/goal-nodes/px-s0.txt
    .venv/bin/python scripts/probes/goal_nodes.py runs/px-ours-s0/checkpoints/last.ckpt \
        --n 300 --seed 1 --at-frames      # the positive control

Goal poses are drawn at random in the room's free space (none within 0.5 m of a start or goal
of the ``--avoid`` episode files, the reported ones), rendered, and scored against the nav
agent's ``goal_candidates`` nearest nodes in feature space (navigate/goal.py). The recorded
poses of the chosen nodes are compared with the goal pose (for diagnosis only; no agent reads a
pose). Per rule:
- "first in": the node ranked first is in the region (``success_m``, ``success_deg``); with
  ``goal_nodes=1`` that is the goal the agent plans to;
- "any in": one of the rule's nodes is (diagnosis.py's "goal localised");
- "all in": every one is (a node outside it is a place where the stop's hop test passes beside
  the goal).
Rules: the default (``goal_nodes`` 5 and 1), the scores that rank the candidates (the pair's
own P(same place), its segment neighbours' median P(reachable) or P(same place) over a window,
their minimum (the default), mean or product, and the candidate's loop-closure partners), the
vote (``nav.goal_vote``: the place most candidates agree on) and "agree" (the default's best
five, kept only where the head takes them for the same place as the best one). The bound is
"any of the candidates in". Positive control (``--at-frames``): goals at the recorded poses of
random exploration frames re-render those frames, so the best candidate should be in the region
almost always.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from vaimitate.config import EvalConfig, NavConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate.diagnosis import pose_error
from vaimitate.navigate.episodes import load_episodes
from vaimitate.navigate.goal import attach_goal, goal_scores
from vaimitate.navigate.nav_build import data_folder, make_nav_agent
from vaimitate.navigate.trials import wilson
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description


def goal_poses(world, rng, n: int, avoid: list, avoid_m: float) -> list[tuple]:
    """``n`` random free poses, none within ``avoid_m`` of an avoided start or goal."""
    out = []
    while len(out) < n:
        p = world.random_free_pose(rng)
        if all(math.hypot(p[0] - q[0], p[1] - q[1]) >= avoid_m for q in avoid):
            out.append(p)
    return out


def goal_parser(doc: str) -> argparse.ArgumentParser:
    """``CHECKPOINT --n --seed --avoid --at-frames``: the random-goal probes' options."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--avoid", nargs="*", default=["default", "extended"])
    ap.add_argument("--at-frames", action="store_true", help="positive control")
    return ap


def draw_goals(world, args: argparse.Namespace, poses: np.ndarray) -> list[tuple]:
    """``args.n`` goal poses: random free ones away from the ``--avoid`` files' starts and
    goals, or (``--at-frames``, the positive control) recorded frames' poses."""
    rng = np.random.default_rng(args.seed)
    if args.at_frames:
        return [tuple(poses[i]) for i in rng.choice(len(poses), args.n, replace=False)]
    avoid = [p for name in args.avoid for e in load_episodes(name)[1] for p in (e.start, e.goal)]
    return goal_poses(world, rng, args.n, avoid, 0.5)


def probe_agent(checkpoint: Path, cfg: NavConfig | None = None) -> tuple:
    """(system, the nav agent with ``cfg`` (the defaults), its dataset's folder, its catalog,
    (F, 3) float64 recorded poses: for diagnosis only)."""
    system = load_system(checkpoint)
    cfg = cfg or NavConfig()
    agent = make_nav_agent(system, checkpoint, cfg)
    folder = data_folder(checkpoint, cfg)
    cat = load_catalog(folder)
    return system, agent, folder, cat, np.asarray(cat.pose, np.float64)


def goal_kind(args: argparse.Namespace) -> str:
    """What the goals are, for a probe's first line."""
    return "exploration frames' poses (positive control)" if args.at_frames else "random poses"


def goal_view(agent, world, goal: tuple) -> np.ndarray:
    """(D,) the agent's unit features of the view rendered at ``goal``."""
    view = world.camera.render(*goal)
    return agent._unit(view if agent.reads_rgb else to_model_view(view[None])[0])


def neighbours(
    fn: Callable, u: np.ndarray, seg: np.ndarray, nodes: np.ndarray, ug: np.ndarray, w: int
) -> np.ndarray:
    """(K,) the median of fn(node + o, goal) over the offsets -w..w in the node's segment."""
    out = np.full((len(nodes), 2 * w + 1), np.nan)
    for c, o in enumerate(range(-w, w + 1)):
        at = np.clip(nodes + o, 0, len(u) - 1)
        ok = seg[at] == seg[nodes]
        if ok.any():
            out[ok, c] = fn(u[at[ok]], np.repeat(ug[None], int(ok.sum()), 0))
    return np.nanmedian(out, 1)


def partners(fn: Callable, u: np.ndarray, pairs: np.ndarray, nodes: np.ndarray, ug: np.ndarray):
    """(K,) the median of fn(partner, goal) over each node's loop-closure partners (nan: none)."""
    out = np.full(len(nodes), np.nan)
    for i, node in enumerate(nodes):
        mate = np.r_[pairs[pairs[:, 0] == node, 1], pairs[pairs[:, 1] == node, 0]]
        if len(mate):
            out[i] = np.median(fn(u[mate], np.repeat(ug[None], len(mate), 0)))
    return out


def main() -> None:
    args = goal_parser(__doc__).parse_args()
    cfg, ecfg = NavConfig(), EvalConfig()
    system, agent, _, _, poses = probe_agent(args.checkpoint, cfg)
    sc, u, graph = agent.scorer, agent.u, agent.memory
    seg, pairs = graph.segment, np.asarray(graph.pairs)
    counts: dict[str, np.ndarray] = {}
    with world_from_description(system.env) as world:
        goals = draw_goals(world, args, poses)
        for goal in goals:
            ug = goal_view(agent, world, goal)
            g = np.asarray(goal, np.float64)

            def add(name: str, nodes, g: np.ndarray = g) -> None:
                m, deg = pose_error(poses[np.asarray(nodes, int)], g)
                ok = (m <= ecfg.success_m) & (deg <= ecfg.success_deg)
                counts.setdefault(name, np.zeros(3, int))
                counts[name] += [ok[0], ok.any(), ok.all()]

            for k in (5, 1):
                add(f"default, {k} node(s)", attach_goal(sc, u, graph, ug, cfg)[:k])
            found, best = goal_scores(sc, u, graph, ug, dataclasses.replace(cfg, window=0))
            add("any candidate (bound)", found)
            near = sc.near(u[found], np.repeat(ug[None], len(found), 0))
            scores = {
                "near alone": near,
                "min(near, reach nbrs w2)": np.minimum(
                    near, neighbours(sc.reach, u, seg, found, ug, 2)
                ),
                "min(near, reach nbrs w4)": np.minimum(
                    near, neighbours(sc.reach, u, seg, found, ug, 4)
                ),
                "min(near, near nbrs w2)": np.minimum(
                    near, neighbours(sc.near, u, seg, found, ug, 2)
                ),
                "mean(near, reach nbrs w2)": (near + neighbours(sc.reach, u, seg, found, ug, 2))
                / 2,
                "min(near, closure partners)": np.fmin(
                    near, partners(sc.near, u, pairs, found, ug)
                ),
            }
            for name, s in scores.items():
                order = found[np.argsort(-s, kind="stable")]
                add(f"{name}, 1", order[:1])
                add(f"{name}, 5", order[:5])
            for r in (10.0, 25.0):
                voted = attach_goal(sc, u, graph, ug, dataclasses.replace(cfg, goal_vote=r))
                add(f"vote r={r:g} k=10", voted)
            top = np.asarray(attach_goal(sc, u, graph, ug, cfg))
            for t in (0.3, 0.5):
                same = sc.near(u[top], np.repeat(u[top[:1]], len(top), 0)) >= t
                same[0] = True
                add(f"agree with the best, P >= {t}", top[same])
    n = len(goals)
    kind = "exploration frames' poses (positive control)" if args.at_frames else "random poses"
    print(f"{args.checkpoint}: {n} goals at {kind}, seed {args.seed}")
    print(f"{'rule':<36} {'first in':>22} {'any in':>22} {'all in':>22}")
    for name, row in counts.items():
        cells = [f"{c:4d}/{n} [{wilson(c, n)[0]:.2f}, {wilson(c, n)[1]:.2f}]" for c in row]
        print(f"{name:<36} {cells[0]:>22} {cells[1]:>22} {cells[2]:>22}")


if __name__ == "__main__":
    main()
