"""Exact k-nearest neighbours over an exploration's frames: step 1 of the nav graph's closures.

The F x F similarities of 70k frames are most of the graph build. They are computed here in a
coarse precision (bfloat16 where the CPU multiplies it natively, 2.5x faster than float32 on
an AMX core), and the coarse values only choose the candidates: every pair that could be among
a frame's k nearest, by a proven error bound. The candidates are then scored again in float64,
which decides the neighbours. So the answer does not depend on the coarse precision (a test
runs both), and of equally near frames the earliest win, because float64 ties only where the
features tie (an identical twin: a view seen again without moving, 42 % of the frames).

Why the candidates hold the answer: with |s~ - s| <= eps for every coarse similarity s~, let
L be the k-th largest s~ over some of a row's columns. Those k columns have s >= L - eps, so
the row's true k-th similarity is >= L - eps, and every column of the true k nearest (ties
included) has s~ >= L - 2 eps. Columns are taken in blocks: a block whose largest s~ is under
L - 2 eps holds no candidate.
"""

from __future__ import annotations

import functools

import numpy as np
import torch

EPS = {torch.bfloat16: 3 * 2**-8 + 2**-15, torch.float32: 1e-4}
"""|coarse - exact| for unit vectors of at most 1,024 dimensions. bfloat16 rounds each input
and the output by at most 2^-8 relative: 2u + u^2 from the inputs (sum |x_i y_i| <= 1 by
Cauchy-Schwarz), u from the output, and under 2^-15 from a float32 sum (``coarse_dtype``
checks the sum is float32). float32: at most 1,024 * 2^-24 * 1.01 for the sum."""


@functools.cache
def coarse_dtype() -> torch.dtype:
    """bfloat16 where the CPU multiplies it natively and sums it in float32, else float32 (an
    emulated bfloat16 matmul is slower than float32's). Either gives the same neighbours."""
    cpu = torch.cpu
    native = any(
        getattr(cpu, f, lambda: False)()
        for f in ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
    )
    ones = torch.ones(1, 4096, dtype=torch.bfloat16)
    wide_sum = (ones @ ones.T).item() == 4096.0  # a bfloat16 sum would stop at 256
    return torch.bfloat16 if native and wide_sum else torch.float32


def nearest(
    x: torch.Tensor,
    segment: torch.Tensor,
    k: int,
    min_gap: int,
    chunk: int = 512,
    coarse: torch.dtype | None = None,
    block: int = 64,
) -> tuple[torch.Tensor, torch.Tensor]:
    """x: (F, D) unit, segment: (F,) -> (F, k) each frame's k nearest columns, in column order,
    and (F, k) their float64 similarities. Frames of the frame's own segment fewer than
    ``min_gap`` apart (itself included) are never neighbours; of equal similarities the lowest
    columns win. ``coarse`` picks the candidates (default ``coarse_dtype()``)."""
    coarse = coarse or coarse_dtype()
    eps, n = EPS[coarse], len(x)
    xc, x64 = x.to(coarse), x.double()
    knn = torch.empty(n, k, dtype=torch.int64)
    val = torch.empty(n, k, dtype=torch.float64)
    every = n < (k + 1) * block  # too few blocks to choose from: every column is a candidate
    for lo in range(0, n, chunk):
        c = min(chunk, n - lo)
        if every:
            rr, cc = (
                t.flatten() for t in torch.meshgrid(torch.arange(c), torch.arange(n), indexing="ij")
            )
        else:
            rr, cc = _candidates(xc[lo : lo + c] @ xc.T, segment, lo, k, min_gap, eps, block)
        v = torch.einsum("md,md->m", x64[lo : lo + c][rr], x64[cc])  # (m,) float64 decides
        own = (segment[lo + rr] == segment[cc]) & ((lo + rr - cc).abs() < min_gap)
        v[own] = -2.0  # the coarse pass already left these out; the all-columns case has not
        knn[lo : lo + c], val[lo : lo + c] = _top_per_row(rr, cc, v, c, k)
    return knn, val


def _candidates(
    s: torch.Tensor, segment: torch.Tensor, lo: int, k: int, min_gap: int, eps: float, block: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """s: (c, F) coarse similarities of rows lo..lo + c -> (m,) rows and (m,) columns of the
    candidates (module docstring). Only block maxima and a few blocks are read after the
    matmul: each full pass over s costs as much as a third of the matmul."""
    c, n = s.shape
    rows = torch.arange(lo, lo + c)
    # a frame's own neighbours in time lie in a band around the diagonal: only its columns
    # are masked (masking all F columns cost twice the similarities, bench/bench_nav.py)
    a, b = max(0, lo - min_gap + 1), min(n, lo + c + min_gap - 1)
    band = torch.arange(a, b)
    own = (segment[rows, None] == segment[None, a:b]) & ((rows[:, None] - band).abs() < min_gap)
    s[:, a:b][own] = -2.0
    whole = n // block * block
    blocks = s[:, :whole].unflatten(1, (whole // block, block))  # a view: no copy
    maxima = blocks.amax(-1)  # (c, F // block)
    top = maxima.topk(k, dim=1).indices  # L from the k most promising blocks
    seen = blocks.gather(1, top[:, :, None].expand(-1, -1, block)).flatten(1).float()
    thr = seen.topk(k, dim=1).values[:, -1] - 2 * eps  # (c,)
    r, bi = (maxima.float() >= thr[:, None]).nonzero(as_tuple=True)
    hit = blocks[r, bi].float() >= thr[r, None]  # (m blocks, block)
    rr = r[:, None].expand(-1, block)[hit]
    cc = (bi[:, None] * block + torch.arange(block))[hit]
    past = s[:, whole:].float() >= thr[:, None]  # the columns past the last whole block
    tr, tc = past.nonzero(as_tuple=True)
    return torch.cat([rr, tr]), torch.cat([cc, tc + whole])


def _top_per_row(
    rr: torch.Tensor, cc: torch.Tensor, v: torch.Tensor, c: int, k: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """(m,) rows, columns and values, at least k per row -> (c, k) each row's k largest, ties
    to the lowest columns, in column order, and (c, k) their values."""
    rows, cols, vals = rr.numpy(), cc.numpy(), v.numpy()
    order = np.lexsort((cols, -vals, rows))  # by row, then largest first, then lowest column
    first = np.searchsorted(rows[order], np.arange(c))
    pick = order[(first[:, None] + np.arange(k)).ravel()]
    top_c, top_v = cols[pick].reshape(c, k), vals[pick].reshape(c, k)
    o = np.argsort(top_c, axis=1)
    return (
        torch.from_numpy(np.take_along_axis(top_c, o, 1)),
        torch.from_numpy(np.take_along_axis(top_v, o, 1)),
    )


def mutual_neighbours(
    feats: np.ndarray,
    segment: np.ndarray,
    k: int,
    max_dist: float,
    min_gap: int,
    chunk: int = 512,
    coarse: torch.dtype | None = None,
) -> np.ndarray:
    """feats: (F, D) unit, segment: (F,) -> (E, 2) pairs i < j that are each other's k nearest
    (``nearest``) with unit distance under ``max_dist``."""
    n = len(feats)
    k = min(k, n - 1)
    if k < 1:
        return np.zeros((0, 2), np.int64)
    knn, val = nearest(
        torch.from_numpy(feats), torch.from_numpy(segment), k, min_gap, chunk, coarse
    )
    dist = (2 - 2 * val).clamp(min=0).sqrt()
    i = torch.arange(n)[:, None].expand(-1, k).flatten()
    j = knn.flatten()
    back = (knn[j] == i[:, None]).any(dim=1)  # i is among j's nearest too
    keep = (dist.flatten() < max_dist) & back & (i < j)
    return torch.stack([i[keep], j[keep]], dim=1).numpy()
