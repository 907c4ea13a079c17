"""Look-alike goals: where does the stack put a goal whose view the room repeats, and does a
direct comparison of the pixels pick the goal's frame better than the reach head's score?

    .venv/bin/python scripts/probes/goal_pixels.py runs/px-ours-s0/checkpoints/last.ckpt \
        --n 500 --seed 0 --montage docs/img/goal-look-alikes.png
    .venv/bin/python scripts/probes/goal_pixels.py runs/px-ours-s0/checkpoints/last.ckpt \
        --n 200 --seed 1 --at-frames      # the positive control

Goals are random free poses in the room, none within 0.5 m of a start or goal of the reported
episode files (``--avoid``). Each goal view is rendered and matched as the nav agent matches it:
the head ranks the frames nearest it in feature space (navigate's goal nodes). The probe then
re-ranks them by a pixel distance in the manner of SeqSLAM (Milford & Wyeth 2012): both 42×42
grey views patch-normalised (each 6×6 patch to zero mean and unit spread), then the mean absolute
difference, the least over horizontal shifts of up to ``--shift`` pixels.

Rules, each an order of the candidates: ``default`` (the agent's: the head's score, best first),
``pixels`` (the pixel distance alone), ``pixels in best k`` (the head's best k re-ordered by
pixels), ``rank sum`` (the sum of the two ranks). Per rule: "first in" (the first node in the
success region, 0.5 m and 45°), "any of 5 in", "all 5 in", and "place > 0.5 m": the goal's place
on the metric map (the median of the first five, as the agent computes it), taken into the room
by a rigid fit of the map to its frames' recorded poses, more than 0.5 m from the goal. It also
prints how many of the goals whose place is off lie within 0.5 m of a wall, and ``--montage``
draws, per row, a goal view, its first three goal nodes and the recorded frame nearest the goal
pose. Poses are read for the report only; no agent reads one.

Positive control (``--at-frames``): a goal at a recorded frame's pose re-renders that frame, so
``pixels`` must put a node in the region first nearly always.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import cv2
import numpy as np
from common import (  # scripts/probes/common.py
    draw_goals,
    goal_kind,
    goal_parser,
    map_fits,
    order_counts,
    print_counts,
    probe_agent,
)

from vaimitate.config import EvalConfig, NavConfig
from vaimitate.data.frames import MemoryFrames
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.world import world_from_description

PATCH = 6
"""side of the patches each view is normalised in (42 = 7 patches)"""


def patch_normalise(v: np.ndarray) -> np.ndarray:
    """v: (..., 42, 42) uint8 -> (..., 42, 42) float32, each PATCH×PATCH patch at zero mean and
    unit spread (a flat patch stays zero): lighting and contrast drop out, layout stays."""
    *lead, h, w = v.shape
    p = v.astype(np.float32).reshape(*lead, h // PATCH, PATCH, w // PATCH, PATCH)
    p = p - p.mean(axis=(-3, -1), keepdims=True)
    p = p / (p.std(axis=(-3, -1), keepdims=True) + 1.0)
    return p.reshape(*lead, h, w)


def pixel_distance(goal: np.ndarray, views: np.ndarray, shift: int) -> np.ndarray:
    """goal: (42, 42), views: (K, 42, 42) patch-normalised -> (K,) the least mean absolute
    difference over horizontal shifts -shift..shift of the overlap."""
    best = np.full(len(views), np.inf, np.float32)
    w = goal.shape[-1]
    for s in range(-shift, shift + 1):
        g = goal[:, max(0, s) : w + min(0, s)]
        v = views[:, :, max(0, -s) : w + min(0, -s)]
        best = np.minimum(best, np.abs(v - g[None]).mean(axis=(1, 2)))
    return best


def orders(found: np.ndarray, d: np.ndarray) -> dict[str, np.ndarray]:
    """found: (K,) candidates best first by the head, d: (K,) their pixel distances -> orders."""
    out = {"default": found, "pixels": found[np.argsort(d, kind="stable")]}
    for k in (5, 16):
        out[f"pixels in best {k}"] = np.r_[found[:k][np.argsort(d[:k], kind="stable")], found[k:]]
    rank_pix = np.argsort(np.argsort(d, kind="stable"), kind="stable")
    out["rank sum"] = found[np.argsort(np.arange(len(found)) + rank_pix, kind="stable")]
    return out


def montage_row(grey: np.ndarray, frames: np.ndarray, nodes: np.ndarray, nearest: int):
    """(42, 42 * 5 + 8) uint8: the goal, its first three nodes and the nearest frame."""
    gap = np.full((42, 2), 255, np.uint8)
    parts = [grey, *(frames[n] for n in nodes[:3]), frames[nearest]]
    return np.concatenate([x for v in parts for x in (v, gap)][:-1], 1)


def main() -> None:
    ap = goal_parser(__doc__)
    ap.add_argument("--shift", type=int, default=4)
    ap.add_argument("--montage", type=Path, default=None)
    args = ap.parse_args()
    cfg, ecfg = NavConfig(), EvalConfig()
    from vaimitate.navigate.diagnosis import pose_error
    from vaimitate.navigate.nav.goal import CANDIDATES, attach_goal

    system, agent, folder, cat, truth = probe_agent(args.checkpoint)
    frames = MemoryFrames(cat, folder / ".cache").array
    pose, part = agent.metric_map
    every = dataclasses.replace(cfg, goal=dataclasses.replace(cfg.goal, nodes=CANDIDATES))
    fits = map_fits(pose, part, truth)
    counts: dict[str, np.ndarray] = {}
    rows, wall = [], {True: [], False: []}  # wall distance of goals whose place is off / not
    with world_from_description(system.env) as world:
        hx, hy = world.room.half
        goals = draw_goals(world, args, truth)
        for goal in goals:
            rgb = world.camera.render(*goal)
            grey = to_model_view(rgb[None])[0]
            ug = agent.embed(rgb if agent.reads_rgb else grey)
            # every candidate, best first by the agent's score (its goal nodes are the first)
            found = np.asarray(attach_goal(agent.scorer, agent.u, cat.segment, ug, every))
            d = pixel_distance(patch_normalise(grey), patch_normalise(frames[found]), args.shift)
            g = np.asarray(goal, np.float64)
            for name, order in orders(found, d).items():
                ok_m, ok_deg = ecfg.success_m, ecfg.success_deg
                row = order_counts(order, truth, g, pose, part, fits, ok_m, ok_deg)
                counts[name] = counts.get(name, 0) + row
                first_in, far = bool(row[0]), bool(row[3])
                if name == "default":
                    wall[far].append(min(hx - abs(g[0]), hy - abs(g[1])))
                    if args.montage and not first_in and len(rows) < 12:
                        m_all, deg_all = pose_error(truth, g)
                        near = np.flatnonzero((m_all <= 0.15) & (deg_all <= 10))
                        best = near[np.argmin(m_all[near])] if len(near) else order[0]
                        rows.append(montage_row(grey, frames, order, int(best)))
    n = len(goals)
    if rows:
        img = np.concatenate(rows, 0)
        cv2.imwrite(str(args.montage), cv2.resize(img, None, fx=2, fy=2, interpolation=0))
    kind = goal_kind(args)
    print(f"{args.checkpoint}: {n} goals at {kind}, seed {args.seed}, shift {args.shift}")
    print_counts("rule", 20, counts, n)
    for far, label in ((True, "over 0.5 m off"), (False, "within 0.5 m")):
        w = np.asarray(wall[far])
        if len(w):
            share, mid = np.mean(w <= 0.5), np.median(w)
            print(f"goals whose default place is {label}: {len(w)}, within 0.5 m of a wall "
                  f"{share:.2f}, median wall distance {mid:.2f} m")  # fmt: skip


if __name__ == "__main__":
    main()
