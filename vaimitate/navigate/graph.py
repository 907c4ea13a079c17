"""The `nav` agent's graph: exploration frames joined by recorded actions and loop closures.

Nodes and action edges are ``TopoMemory``'s (memory.py). Loop closures are found as SPTM finds
them, with its sequence check:

1. candidates: pairs of frames that are mutual ``candidates`` nearest neighbours in unit
   feature space under ``closure_dist`` (``mutual_neighbours``; frames of one segment fewer
   than ``min_gap`` apart left out; of equally near frames the earliest, since twins are
   common). scripts/probes/closures.py measured the
   alternative, every second frame's 8 nearest: 73 % of them right against 93 % here, and the
   head's score did not make up the difference;
2. score: P(same place) of the pair, both orders averaged (the head reads i before j);
3. verify: the median, over offsets o in -window..window, of P(reachable) of the aligned pair
   (i + o, j + o) (both inside their segments). A true closure's neighbours are at most 2|o|
   actions apart, so reachable; a look-alike's neighbours are not;
4. keep the best ``max_closures`` whose score and verified median are both >= ``closure_p``
   (with ``closures_per_frame`` > 0, at most that many at any one frame, best first).

``closures=mutual`` keeps step 1 alone (the ablation). The closures are cached beside the
shards, keyed by features, heads and settings.
"""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

import numpy as np
import torch

from vaimitate.config import NavConfig
from vaimitate.data.frames import Catalog
from vaimitate.navigate.memory import TopoMemory, load_pairs, save_atomic
from vaimitate.navigate.neighbours import mutual_neighbours
from vaimitate.navigate.scores import HeadScore


def _aligned(
    segment: np.ndarray, pairs: np.ndarray, window: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(C, 2) pairs -> ok (C, 2 window + 1): the offsets o in -window..window where (i + o,
    j + o) stays inside both segments (o = 0 always does); the distinct aligned pairs (K,) i
    and (K,) j; and (ok.sum(),) each ok entry's index among them.

    Candidates come in runs along a revisit ((i, j), (i + 1, j + 1), ...), so most aligned pairs
    recur at other offsets of other candidates: each distinct one is scored once."""
    n = len(segment)
    offsets = np.arange(-window, window + 1)
    i, j = pairs[:, :1] + offsets, pairs[:, 1:] + offsets  # (C, 2 window + 1) each
    ok = (i >= 0) & (j < n) & (i < n) & (j >= 0)
    ok[ok] &= (segment[i[ok]] == segment[np.broadcast_to(pairs[:, :1], i.shape)[ok]]) & (
        segment[j[ok]] == segment[np.broadcast_to(pairs[:, 1:], j.shape)[ok]]
    )
    key, where = np.unique(i[ok] * n + j[ok], return_inverse=True)
    return ok, key // n, key % n, where.ravel()


def offset_scores(
    scorer: HeadScore, u: np.ndarray, segment: np.ndarray, pairs: np.ndarray, window: int
) -> np.ndarray:
    """(C, 2) pairs -> (C, 2 window + 1) P(reachable) of the aligned pairs (i + o, j + o), o in
    -window..window; NaN where an offset leaves either segment (o = 0 never does)."""
    ok, i, j, where = _aligned(segment, pairs, window)
    scores = np.full(ok.shape, np.nan, np.float32)
    if len(i):
        scores[ok] = scorer.over(u).reach(i, j)[where]
    return scores


def near_and_offset_scores(
    scorer: HeadScore, u: np.ndarray, segment: np.ndarray, pairs: np.ndarray, window: int
) -> tuple[np.ndarray, np.ndarray]:
    """(C, 2) pairs -> ``offset_scores`` and (C,) P(the same place) of the pairs themselves,
    from one pass of the head: they are gap bins of the same probabilities, and each pair is
    its own aligned pair at o = 0."""
    ok, i, j, where = _aligned(segment, pairs, window)
    scores = np.full(ok.shape, np.nan, np.float32)
    same = np.zeros(ok.shape, np.float32)
    if len(i):
        p_near, p_reach = scorer.over(u).near_reach(i, j)
        scores[ok], same[ok] = p_reach[where], p_near[where]
    return scores, same[:, window]


def verify(
    scorer: HeadScore, u: np.ndarray, segment: np.ndarray, pairs: np.ndarray, window: int
) -> np.ndarray:
    """(C, 2) pairs -> (C,) median P(reachable) of the aligned pairs (i + o, j + o), o in
    -window..window, over the offsets where both stay inside their segments (o = 0 always)."""
    return np.nanmedian(offset_scores(scorer, u, segment, pairs, window), axis=1)


def verified_closures(
    scorer: HeadScore, u: np.ndarray, segment: np.ndarray, cfg: NavConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Steps 1-4 of the module docstring -> (E, 2) pairs i < j, (E,) their verified scores."""
    pairs = mutual_neighbours(u, segment, cfg.candidates, cfg.closure_dist, cfg.min_gap)
    aligned, score = near_and_offset_scores(scorer, u, segment, pairs, cfg.window)  # steps 2, 3
    keep = score >= cfg.closure_p
    pairs, score = pairs[keep], score[keep]
    checked = np.nanmedian(aligned[keep], axis=1)
    ok = checked >= cfg.closure_p
    pairs, checked = pairs[ok], np.minimum(checked[ok], score[ok])
    best = np.argsort(-checked, kind="stable")
    if cfg.closures_per_frame > 0:
        best = per_frame(best, pairs, cfg.closures_per_frame, len(u))
    best = best[: cfg.max_closures]
    return pairs[best], checked[best]


def per_frame(order: np.ndarray, pairs: np.ndarray, limit: int, n: int) -> np.ndarray:
    """(C,) closure indices, best first -> those kept greedily while both of a closure's
    frames have fewer than ``limit`` kept closures. Why: the best-scored closures crowd into
    the room's distinctive places (scripts/probes/closure_verify.py: the best 50,000 leave
    9 % of the frames outside the largest strongly connected component), and a place needs
    one closure, not twenty."""
    count = np.zeros(n, np.int32)
    kept = np.zeros(len(order), bool)
    for k, c in enumerate(order):
        i, j = pairs[c]
        if count[i] < limit and count[j] < limit:
            kept[k] = True
            count[i] += 1
            count[j] += 1
    return order[kept]


BUILD_CODE = ("graph.py", "neighbours.py", "scores.py", "memory.py")
"""The modules whose code decides the closures: their source is in the cache key. A version
number bumped by hand was not enough: round 13's seed-0 reported runs read a cache written by
a working copy between two commits, with the version already bumped, and the committed code
builds 1,852 other closures of the 50,000 there (docs/nav-study.md, round 14)."""


def build_code() -> bytes:
    """The source of ``BUILD_CODE`` and the torch version (its kernels round the scores)."""
    here = Path(__file__).parent
    return b"".join((here / name).read_bytes() for name in BUILD_CODE) + torch.__version__.encode()


def cache_key(u: np.ndarray, scorer: HeadScore, cfg: NavConfig) -> str:
    """Features, heads, every closure setting and the build's code (``build_code``): a change in
    any one builds anew."""
    key = hashlib.sha256(u.tobytes())
    buf = io.BytesIO()
    torch.save(scorer.heads.state_dict(), buf)
    key.update(buf.getvalue())
    settings = (
        cfg.score,
        cfg.closures,
        cfg.candidates,
        cfg.closure_dist,
        cfg.min_gap,
        cfg.window,
        cfg.closure_p,
        cfg.max_closures,
        *((cfg.closures_per_frame,) if cfg.closures_per_frame else ()),
    )
    key.update(repr(settings).encode())
    key.update(build_code())
    return key.hexdigest()[:16]


def graph_closures(
    scorer: HeadScore, u: np.ndarray, cat: Catalog, folder: Path, cfg: NavConfig
) -> np.ndarray:
    """(E, 2) the loop closures over ``folder``'s frames (u: their (F, D) unit features),
    cached in ``folder/.cache``."""
    cache = folder / ".cache" / f"nav-closures-{cache_key(u, scorer, cfg)}.npy"
    pairs = load_pairs(cache)
    if pairs is None:
        if cfg.closures == "mutual":  # step 1 alone
            pairs = mutual_neighbours(u, cat.segment, cfg.candidates, cfg.closure_dist, cfg.min_gap)
        else:
            pairs, _ = verified_closures(scorer, u, cat.segment, cfg)
        save_atomic(cache, pairs)
    return pairs


def graph_on(
    u: np.ndarray, cat: Catalog, pairs: np.ndarray, folder: Path, cfg: NavConfig
) -> TopoMemory:
    """The graph of ``cat``'s recorded actions and these (E, 2) closures."""
    graph = TopoMemory.build(u, cat.action, pairs, cfg.closure_cost, source=folder)
    graph.segment = cat.segment
    return graph


def build_graph(
    scorer: HeadScore, u: np.ndarray, cat: Catalog, folder: Path, cfg: NavConfig
) -> TopoMemory:
    """The graph over ``folder``'s frames with all their closures (``graph_closures``)."""
    return graph_on(u, cat, graph_closures(scorer, u, cat, folder, cfg), folder, cfg)
