"""Do the graph build's fast paths keep the closures? The build against the plain one on a
checkpoint's real frames, each timed.

    .venv/bin/python scripts/probes/build_paths.py runs/px-ours-s0/checkpoints/last.ckpt \
        --data data/exploration

The fast paths (graph.py, neighbours.py, scores.py): the candidates chosen on bfloat16
similarities by a proven bound and decided in float64, ties to the lowest column (round 14; the
top-k from float32 block maxima before it), and the reach head on pairs by index with its first
layer split per frame, each aligned pair scored once. The plain path, written out here as the
reference, is the build before them: ``torch.topk`` over every column of each row's float32
similarities (ties as its implementation leaves them), and the head called on both orders of
every pair at every offset. Both keep the best closures with the same settings (``nav.*``
defaults). It prints each stage's time, how many candidates and closures differ, the same with
frames of identical features counted as one (where a tie between twins is all that differs), and
the largest score difference. Controls: the plain candidates twice (0 differ: the count is
repeatable) and one candidate fewer (many differ: the count can see a change). Exactness: the
candidates chosen in float32 instead of bfloat16 (0 differ: the precision only picks
candidates), and the k nearest of ``--rows`` random frames against float64 over every column (0
differ).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from vaimitate.config import NavConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.navigate.graph import per_frame, verified_closures
from vaimitate.navigate.nav_build import node_features
from vaimitate.navigate.neighbours import coarse_dtype, mutual_neighbours, nearest
from vaimitate.navigate.scores import HeadScore, both_ways


def plain_mutual(u: np.ndarray, segment: np.ndarray, k: int, max_dist: float, gap: int):
    """memory.mutual_neighbours with the full-row top-k (its code before the blocked top-k)."""
    x, seg, n = torch.from_numpy(u), torch.from_numpy(segment), len(u)
    idx = torch.arange(n)
    knn, kdist = torch.empty(n, k, dtype=torch.int64), torch.empty(n, k)
    for lo in range(0, n, 512):
        rows = idx[lo : lo + 512]
        cos = x[rows] @ x.T
        a, b = max(0, lo - gap + 1), min(n, lo + len(rows) + gap - 1)
        same = seg[rows, None] == seg[None, a:b]
        cos[:, a:b][same & ((rows[:, None] - idx[None, a:b]).abs() < gap)] = -2.0
        top = cos.topk(k, dim=1)
        knn[lo : lo + 512] = top.indices
        kdist[lo : lo + 512] = (2 - 2 * top.values).clamp(min=0).sqrt()
    i, j = idx[:, None].expand(-1, k).flatten(), knn.flatten()
    keep = (kdist.flatten() < max_dist) & (knn[j] == i[:, None]).any(1) & (i < j)
    return torch.stack([i[keep], j[keep]], 1).numpy()


def plain_closures(scorer: HeadScore, u: np.ndarray, segment: np.ndarray, cfg: NavConfig):
    """graph.verified_closures with the plain paths -> pairs, their kept scores, candidates."""
    cand = plain_mutual(u, segment, cfg.candidates, cfg.closure_dist, cfg.min_gap)
    near = np.concatenate(
        [both_ways(scorer.near, u[p[:, 0]], u[p[:, 1]]) for p in np.array_split(cand, 16)]
    )
    pairs, score = cand[near >= cfg.closure_p], near[near >= cfg.closure_p]
    n, cols = len(u), []
    for o in range(-cfg.window, cfg.window + 1):
        i, j = pairs[:, 0] + o, pairs[:, 1] + o
        ok = (i >= 0) & (j < n) & (i < n) & (j >= 0)
        ok[ok] &= (segment[i[ok]] == segment[pairs[ok, 0]]) & (
            segment[j[ok]] == segment[pairs[ok, 1]]
        )
        col = np.full(len(pairs), np.nan, np.float32)
        col[ok] = both_ways(scorer.reach, u[i[ok]], u[j[ok]])
        cols.append(col)
    checked = np.nanmedian(np.stack(cols, 1), axis=1)
    ok = checked >= cfg.closure_p
    pairs, checked = pairs[ok], np.minimum(checked[ok], score[ok])
    best = per_frame(np.argsort(-checked, kind="stable"), pairs, cfg.closures_per_frame, n)
    best = best[: cfg.max_closures]
    return pairs[best], checked[best], cand


def differ(a: np.ndarray, b: np.ndarray, rep: np.ndarray | None = None) -> int:
    """How many pairs are in one set and not the other; with rep (F,), frames of one class
    (identical features: a view seen again without moving) count as one."""
    if rep is not None:
        a, b = np.sort(rep[a], axis=1), np.sort(rep[b], axis=1)
    return len({tuple(p) for p in a.tolist()} ^ {tuple(p) for p in b.tolist()})


def twins(u: np.ndarray) -> np.ndarray:
    """(F, D) -> (F,) the first frame with exactly the same features as each frame."""
    _, first, inverse = np.unique(u, axis=0, return_index=True, return_inverse=True)
    return first[inverse.ravel()]


def brute_check(u: np.ndarray, segment: np.ndarray, k: int, gap: int, rows: int) -> int:
    """How many of ``rows`` random frames' k nearest (``nearest``) differ from float64 over
    every column, the own segment's band masked, ties to the lowest column."""
    x, seg = torch.from_numpy(u), torch.from_numpy(segment)
    knn, _ = nearest(x, seg, k, gap)
    pick = torch.from_numpy(np.random.default_rng(0).choice(len(u), rows, replace=False))
    cos = x[pick].double() @ x.double().T
    cols = torch.arange(len(u))
    cos[(seg[pick, None] == seg[None]) & ((pick[:, None] - cols).abs() < gap)] = -2.0
    want = np.sort(np.argsort(-cos.numpy(), axis=1, kind="stable")[:, :k], axis=1)
    return int((want != knn[pick].numpy()).any(axis=1).sum())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--rows", type=int, default=2048, help="frames checked against float64")
    args = ap.parse_args()
    cfg = NavConfig(data=str(args.data))
    system, cat = load_system(args.checkpoint), load_catalog(args.data)
    _, u = node_features(system, args.checkpoint, args.data, cat)
    scorer = HeadScore(system, system.reach_heads)
    t = time.perf_counter()
    cand_fast = mutual_neighbours(u, cat.segment, cfg.candidates, cfg.closure_dist, cfg.min_gap)
    t_cand_fast = time.perf_counter() - t
    t = time.perf_counter()
    cand_plain = plain_mutual(u, cat.segment, cfg.candidates, cfg.closure_dist, cfg.min_gap)
    t_cand_plain = time.perf_counter() - t
    t = time.perf_counter()
    fast, fast_s = verified_closures(scorer, u, cat.segment, cfg)
    t_fast = time.perf_counter() - t
    t = time.perf_counter()
    plain, plain_s, _ = plain_closures(scorer, u, cat.segment, cfg)
    t_plain = time.perf_counter() - t
    common = {tuple(p): s for p, s in zip(plain.tolist(), plain_s, strict=True)}
    gaps = [
        abs(s - common[tuple(p)])
        for p, s in zip(fast.tolist(), fast_s, strict=True)
        if tuple(p) in common
    ]
    again = plain_mutual(u, cat.segment, cfg.candidates, cfg.closure_dist, cfg.min_gap)
    print(f"frames {len(u)}, torch threads {torch.get_num_threads()}, coarse {coarse_dtype()}")
    print(
        f"candidates: fast {len(cand_fast)} in {t_cand_fast:.1f} s, plain {len(cand_plain)} "
        f"in {t_cand_plain:.1f} s, differ {differ(cand_fast, cand_plain)}"
    )
    print(
        f"closures: fast {len(fast)} in {t_fast:.1f} s, plain {len(plain)} in {t_plain:.1f} s, "
        f"differ {differ(fast, plain)}"
    )
    rep = twins(u)
    size = np.bincount(rep, minlength=len(u))
    print(
        f"frames with an identical twin: {int((size[rep] > 1).sum())} "
        f"in {int((size > 1).sum())} sets"
    )
    print(
        f"identical views as one: candidates differ {differ(cand_fast, cand_plain, rep)}, "
        f"closures differ {differ(fast, plain, rep)}"
    )
    print(f"largest score difference on common closures: {max(gaps, default=0.0):.2e}")
    print(
        f"control, the plain candidates twice: differ {differ(cand_plain, again)} (0: repeatable)"
    )
    k, gap = cfg.candidates, cfg.min_gap
    as32 = mutual_neighbours(u, cat.segment, k, cfg.closure_dist, gap, coarse=torch.float32)
    print(f"exact, float32 candidates: differ {differ(cand_fast, as32)} (0: precision only picks)")
    wrong = brute_check(u, cat.segment, k, gap, args.rows)
    print(f"exact, {args.rows} frames' {k} nearest against float64 brute force: differ {wrong}")
    fewer = mutual_neighbours(u, cat.segment, cfg.candidates - 1, cfg.closure_dist, cfg.min_gap)
    print(f"control, one candidate fewer: differ {differ(cand_fast, fewer)} (> 0: it can see one)")


if __name__ == "__main__":
    main()
