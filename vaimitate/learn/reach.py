"""`fit`'s reach stage, its parts: pair labels, a reachability head and a local controller.

After the main fit, every frame of the dataset is encoded once (by the trained state model:
unit features u = φ/‖φ‖, or by a pixel encoder), and two small heads (models/reach.py) learn
from pairs of them:

- reachability: gap-bin labels (``gap_bins``). Positives are pairs of one training segment
  0..max_gap actions apart (i before j). Negatives are pairs of two different segments (weight
  1) and pairs of one segment at least ``far_gap`` actions apart (weight ``far_weight``: a random
  walk in a small room comes back, so they are not sure negatives). A pair of two segments that
  happen to cross is label noise we accept, as SPTM does.
- local controller: the first movement action from frame i toward frame i + g, g in
  1..controller_gap, of one segment (a no-op first is skipped to the next recorded move).

learn/reach_stage.py runs the stage (the pixel encoder for ``reach.encoder=pixels``, then the
heads, each under a Lightning Trainer: learn/reach_fit.py) and saves the heads in the checkpoint
under ``reach``; their calibration here (``calibration``) on held-out segments against recorded
pose distance goes into summary.json (poses label the report only, never a training pair).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from vaimitate.config import NOOP, ConfigError, ReachConfig
from vaimitate.data.frames import Catalog
from vaimitate.learn.odometry import relative
from vaimitate.models.reach import PairHeads, gap_bins

FAR = -1
"""gap label of a pair that is far (another segment, or far apart in one)"""
ENCODERS = ("features", "pixels", "rgb", "trunk")
"""reach.encoder: what the heads read (learn/reach_stage.py)"""
DIST_BINS_M = (0.0, 0.25, 0.5, 1.0, 2.0, float("inf"))
"""calibration: true distance bins of the held-out pairs"""


def check_reach_config(cfg: ReachConfig) -> None:
    """A ConfigError for a setting the stage cannot train with."""
    for key in ("steps", "batch_size", "hidden", "reach", "max_gap", "controller_gap"):
        if getattr(cfg, key) < 1:
            raise ConfigError(f"reach.{key} must be at least 1, got {getattr(cfg, key)}")
    if not 0 <= cfg.near < cfg.reach < cfg.max_gap < cfg.far_gap:
        raise ConfigError(
            "reach needs 0 <= near < reach < max_gap < far_gap, got "
            f"{cfg.near}, {cfg.reach}, {cfg.max_gap}, {cfg.far_gap}"
        )
    if not 0 <= cfg.far_weight <= 1 or cfg.lr <= 0 or cfg.encoder_lr <= 0:
        raise ConfigError(
            "reach.far_weight must be in [0, 1] and reach.lr and reach.encoder_lr positive"
        )
    if cfg.encoder not in ENCODERS:
        raise ConfigError(f"unknown reach.encoder '{cfg.encoder}' (valid: {', '.join(ENCODERS)})")
    if cfg.encoder_steps < 0 or cfg.encoder_batch < 1:
        raise ConfigError("reach.encoder_steps must be >= 0 and reach.encoder_batch >= 1")


class Frames:
    """Per-frame segment bounds of a set of segments, for sampling pairs inside them."""

    def __init__(self, spans: np.ndarray, n_frames: int):
        """spans: (G, 2) [first frame, transitions] of the chosen segments."""
        self.index = np.concatenate([np.arange(f, f + n + 1) for f, n in spans])  # (N,)
        self.end = np.full(n_frames, -1, np.int64)  # last frame of each frame's segment
        self.seg = np.full(n_frames, -1, np.int64)
        for g, (f, n) in enumerate(spans):
            self.end[f : f + n + 1], self.seg[f : f + n + 1] = f + n, g

    def ahead(self, n: int, lo: int, hi: int, rng: np.random.Generator) -> np.ndarray:
        """(n, 2) pairs (i, i + g) of one segment, g ~ U[lo, hi] (fewer if segments are short)."""
        out = []
        for _ in range(20):  # rejection: most draws fit in a segment
            i = rng.choice(self.index, 2 * n)
            j = i + rng.integers(lo, hi + 1, 2 * n)
            ok = j <= self.end[i]
            out.append(np.stack([i[ok], j[ok]], 1))
            if sum(len(o) for o in out) >= n:
                break
        return np.concatenate(out)[:n]

    def across(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """(n, 2) pairs of frames of two different segments."""
        i, j = rng.choice(self.index, 2 * n), rng.choice(self.index, 2 * n)
        keep = self.seg[i] != self.seg[j]
        return np.stack([i[keep], j[keep]], 1)[:n]


def reach_pairs(
    frames: Frames, n: int, cfg: ReachConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n labelled pairs: (n, 2) frames, (n,) int64 gap bin (``gap_bins``), (n,) float32 loss
    weight. Half are one segment's pairs 0..max_gap apart, a third other-segment negatives (bin
    3), the rest one segment's pairs at least far_gap apart (bin 3, weight far_weight)."""
    pos = frames.ahead(n // 2, 0, cfg.max_gap, rng)
    far_same = frames.ahead(n - n // 2 - n // 3, cfg.far_gap, 4 * cfg.far_gap, rng)
    across = frames.across(n - len(pos) - len(far_same), rng)
    pairs = np.concatenate([pos, far_same, across])
    gap = np.r_[pos[:, 1] - pos[:, 0], np.full(len(far_same) + len(across), FAR)]
    bins = gap_bins(torch.from_numpy(gap), cfg.near, cfg.reach, cfg.max_gap).numpy()
    weight = np.r_[np.ones(len(pos)), np.full(len(far_same), cfg.far_weight), np.ones(len(across))]
    return pairs, bins, weight.astype(np.float32)


def controller_pairs(
    frames: Frames, action: np.ndarray, n: int, cfg: ReachConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """(m, 2) pairs 1..controller_gap apart and (m,) the first movement action between them."""
    pairs = frames.ahead(n, 1, cfg.controller_gap, rng)
    label = np.full(len(pairs), -1, np.int64)
    for o in range(cfg.controller_gap):  # the first recorded action that is not a no-op
        at = pairs[:, 0] + o
        a = np.where(at < pairs[:, 1], action[np.minimum(at, len(action) - 1)], -1)
        fill = (label < 0) & (a >= 0) & (a != NOOP)
        label[fill] = a[fill]
    keep = label >= 0
    return pairs[keep], label[keep]


def _auc(score: np.ndarray, positive: np.ndarray) -> float | None:
    """Area under the ROC curve (rank form); None without both classes."""
    n_pos, n_neg = int(positive.sum()), int((~positive).sum())
    if not n_pos or not n_neg:
        return None
    ranks = np.empty(len(score))
    ranks[np.argsort(score, kind="stable")] = np.arange(1, len(score) + 1)
    return float((ranks[positive].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


@torch.no_grad()
def calibration(
    heads: PairHeads,
    u: torch.Tensor,
    cat: Catalog,
    spans: np.ndarray,
    cfg: ReachConfig,
    seed: int,
    n: int = 20000,
) -> dict[str, Any]:
    """The heads on held-out segments: P(same place) and P(reachable) by true distance, the
    AUC of P(same place) for "within 0.5 m and 45°", and the controller's accuracy by gap."""
    rng = np.random.default_rng([seed, 0xCA1])
    frames = Frames(spans, len(u))
    if len(frames.index) < 2:
        return {}
    pairs = np.concatenate([frames.ahead(n // 2, 0, cfg.max_gap, rng), frames.across(n, rng)])
    pairs = pairs[: n + n // 2]
    p = heads.reach(u[pairs[:, 0]], u[pairs[:, 1]]).float().softmax(-1).numpy()
    near, reach = p[:, 0], p[:, :2].sum(1)
    pose = cat.pose.astype(np.float64)
    m, deg = relative(pose, pairs)
    region = (m <= 0.5) & (deg <= 45)
    by_distance = []
    for lo, hi in zip(DIST_BINS_M[:-1], DIST_BINS_M[1:], strict=True):
        sel = (m >= lo) & (m < hi)
        by_distance.append(
            {
                "m": [lo, hi if np.isfinite(hi) else None],
                "pairs": int(sel.sum()),
                "p_near": round(float(near[sel].mean()), 3) if sel.any() else None,
                "p_reach": round(float(reach[sel].mean()), 3) if sel.any() else None,
            }
        )
    sure = near >= 0.9
    # the hard case: two views of one segment up to far_gap actions apart, often a few
    # steps to the side of each other (the dev stops beside the goal)
    one = frames.ahead(n // 2, 0, cfg.far_gap, rng)
    p_one = heads.reach(u[one[:, 0]], u[one[:, 1]]).float().softmax(-1)[:, 0].numpy()
    m_one, deg_one = relative(pose, one)
    auc_one = _auc(p_one, (m_one <= 0.5) & (deg_one <= 45))
    cpairs, label = controller_pairs(frames, cat.action, n, cfg, rng)
    pred = heads.controller(u[cpairs[:, 0]], u[cpairs[:, 1]]).argmax(-1).numpy()
    gaps = cpairs[:, 1] - cpairs[:, 0]
    by_gap = [
        round(float((pred[gaps == g] == label[gaps == g]).mean()), 3) if (gaps == g).any() else None
        for g in range(1, cfg.controller_gap + 1)
    ]
    return {
        "pairs": len(pairs),
        "by_distance": by_distance,
        "auc_near_vs_region": round(_auc(near, region) or float("nan"), 4),
        "auc_near_vs_region_one_segment": round(auc_one or float("nan"), 4),
        "precision_near_0.9": round(float(region[sure].mean()), 4) if sure.any() else None,
        "share_near_0.9": round(float(sure.mean()), 4),
        "controller_acc_by_gap": by_gap,
    }


@torch.no_grad()
def encode_frames(system: torch.nn.Module, frames: np.ndarray, batch: int = 2048) -> np.ndarray:
    """frames: (F, 42, 42) uint8 -> (F, D) float32 φ of ``system.encode``, in batches."""
    out = []
    for lo in range(0, len(frames), batch):
        obs = torch.from_numpy(np.ascontiguousarray(frames[lo : lo + batch]))[:, None]
        out.append(system.encode(obs).float().cpu().numpy())
    return np.concatenate(out) if out else np.zeros((0, 1), np.float32)


def unit_features(system: torch.nn.Module, frames: np.ndarray, batch: int = 2048) -> np.ndarray:
    """frames: (F, 42, 42) uint8 -> (F, D) float32 unit features φ/‖φ‖ of ``system.encode``."""
    return F.normalize(torch.from_numpy(encode_frames(system, frames, batch)), dim=-1).numpy()
