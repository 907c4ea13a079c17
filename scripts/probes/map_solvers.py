"""Is GTSAM's pose-graph optimiser as good a metric map as ours? (navigate/nav/posegraph.py)

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/map_solvers.py \
        runs/px/checkpoints/last.ckpt --data data/exploration --out docs/results/map-solvers.json

(GTSAM is not a dependency of vaimitate: ``.venv/bin/pip install gtsam==4.3.0`` first.)

The nav agent's inputs are built the product's way (build.node_features, the score's head,
build.graph_closures through the dataset's Cache, the segment odometry), and the map is solved
by four solvers on the same (F, 3) local poses and (C, 2) closures:

- ``ours``: ``posegraph.solve`` (angular synchronisation, then sparse least squares for the
  offsets, Cauchy-reweighted for 6 rounds, the 0.5 m / 45° cut, a last solve on the kept);
- ``gtsam``: one Pose2 per segment, a BetweenFactorPose2 per closure across segments
  (T_a^-1 T_b = L_i L_j^-1), a Cauchy m-estimator on a noise of ``SIGMA_M`` in position and
  ``SIGMA_DEG`` in heading on the two frames' relative pose, a prior on one segment per
  connected set, a start from the best-supported spanning tree of the closures, then
  Levenberg-Marquardt; then the same cut and a last (plain Gaussian) solve on the kept;
- ``gtsam from ours``: the same, started from ours' map (is a gap the start or the cost?);
- ``ours iters=2000``: ours with 10x the power iterations of its headings (a diagnosis: on
  491 segments 200 may stop short of the leading eigenvector).

Each is scored against the recorded poses (the report's answer key only; no solver reads
one): wall time; the share of frames in the largest connected set (placed); the median and p90
position (m) and heading (deg) error of that set's frames after its best rigid fit into the
room; the closures across segments each keeps and drops, with the precision of each part
(wrong: frames recorded more than 0.5 m or 45° apart, diagnosis.CLOSURE_M/CLOSURE_DEG), and
how often the solvers' keep masks agree.

Positive control: ``--inject`` (2 %) of the closures again as wrong ones (random pairs of frames
of different segments recorded more than 1 m apart) are added; each solver should drop nearly
all of them, and place the frames about as well as without them.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from importlib.metadata import version
from pathlib import Path

import gtsam
import numpy as np
from common import align  # scripts/probes/common.py
from scipy import sparse
from scipy.sparse import csgraph

from vaimitate.config import NavConfig
from vaimitate.data.frames import load_catalog
from vaimitate.learn.checkpoint import load_system
from vaimitate.learn.odometry import catalog_odometry
from vaimitate.navigate.diagnosis import CLOSURE_DEG, CLOSURE_M, pose_error
from vaimitate.navigate.nav import posegraph
from vaimitate.navigate.nav.build import graph_closures, node_features
from vaimitate.navigate.nav.cache import Cache
from vaimitate.navigate.nav.scores import SCORES

SIGMA_M = 0.15
"""position sigma of a closure (m): ours' Cauchy scale"""
SIGMA_DEG = 13.5
"""heading sigma (deg): 45° x 0.15 / 0.5, so that the cut (0.5 m, 45°) is the same 3.3 sigma on
both, and a closure 45° off weighs what one 0.5 m off does"""
CUT_M, CUT_DEG = 0.5, 45.0
"""the cut after the robust solve, as ours"""


def _pose2(p: np.ndarray) -> gtsam.Pose2:
    return gtsam.Pose2(float(p[0]), float(p[1]), float(p[2]))


def tree_start(n: int, a: np.ndarray, b: np.ndarray, rel: list) -> np.ndarray:
    """(n, 3) segment poses composed outward from a root per connected set along the spanning
    tree of the segment pairs with the most closures (each tree edge: its pair's first one)."""
    pair = np.minimum(a, b) * n + np.maximum(a, b)
    keys, first, count = np.unique(pair, return_index=True, return_counts=True)
    u, v = keys // n, keys % n
    tree = csgraph.minimum_spanning_tree(sparse.coo_matrix((1.0 / count, (u, v)), (n, n)))
    degree = np.bincount(np.r_[u, v], np.r_[count, count], n)
    _, label = csgraph.connected_components(tree, directed=False)
    edge = dict(zip(keys.tolist(), first.tolist(), strict=True))
    start = [gtsam.Pose2()] * n
    for c in np.unique(label):
        members = np.flatnonzero(label == c)
        order, pred = csgraph.breadth_first_order(tree, members[np.argmax(degree[members])], False)
        for s in order[1:]:
            p = pred[s]
            e = edge[min(p, s) * n + max(p, s)]
            start[s] = start[p].compose(rel[e] if a[e] == p else rel[e].inverse())
    return np.array([[t.x(), t.y(), t.theta()] for t in start])


def _lm(n, a, b, rel, cov, start, robust: bool) -> np.ndarray:
    """(n, 3) segment poses by Levenberg-Marquardt from ``start`` (n, 3), one prior per
    connected set of the closures (a, b) (E,)."""
    graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    cauchy = gtsam.noiseModel.mEstimator.Cauchy.Create(1.0)  # on the whitened error
    for k in range(len(a)):
        noise = gtsam.noiseModel.Gaussian.Covariance(cov[k])
        if robust:
            noise = gtsam.noiseModel.Robust.Create(cauchy, noise)
        graph.add(gtsam.BetweenFactorPose2(int(a[k]), int(b[k]), rel[k], noise))
    link = sparse.coo_matrix((np.ones(len(a)), (a, b)), (n, n))
    _, label = csgraph.connected_components(link, directed=False)
    _, root = np.unique(label, return_index=True)
    tight = gtsam.noiseModel.Isotropic.Sigma(3, 1e-4)
    for s in range(n):
        values.insert(s, _pose2(start[s]))
    for s in root:
        graph.add(gtsam.PriorFactorPose2(int(s), _pose2(start[s]), tight))
    out = gtsam.LevenbergMarquardtOptimizer(graph, values, gtsam.LevenbergMarquardtParams())
    result = out.optimize()
    return np.array([[t.x(), t.y(), t.theta()] for t in (result.atPose2(s) for s in range(n))])


def gtsam_solve(local: np.ndarray, segment: np.ndarray, pairs: np.ndarray, start=None):
    """``posegraph.solve``'s contract with GTSAM: local (F, 3), segment (F,), pairs (E, 2) ->
    (F, 3) poses, (F,) connected-set ids, (E,) bool kept. ``start``: (F, 3) frame poses to
    start from (else the spanning tree)."""
    _, seg = np.unique(segment, return_inverse=True)
    n = int(seg.max()) + 1
    across = seg[pairs[:, 0]] != seg[pairs[:, 1]]
    i, j = pairs[across, 0], pairs[across, 1]
    a, b = seg[i], seg[j]
    rel = [_pose2(local[p]).compose(_pose2(local[q]).inverse()) for p, q in zip(i, j, strict=True)]
    # the factor's error is Ad(L_j) Log(W_i^-1 W_j): the noise on the frames' relative pose,
    # moved into segment b's frame, so the whitened error is the frames' own misfit
    sigma = np.diag([SIGMA_M**2, SIGMA_M**2, math.radians(SIGMA_DEG) ** 2])
    ad = np.array([_pose2(local[q]).AdjointMap() for q in j]).reshape(-1, 3, 3)
    cov = ad @ sigma @ ad.transpose(0, 2, 1)  # (E, 3, 3)
    if start is None:
        t0 = tree_start(n, a, b, rel)
    else:  # a segment's first frame is its origin: its pose is the segment's
        t0 = start[np.unique(seg, return_index=True)[1]]
    t = _lm(n, a, b, rel, cov, t0, robust=True)
    pose = posegraph.place(local, seg, t[:, 2], t[:, :2])
    m, deg = pose_error(pose[i], pose[j])
    ok = (m <= CUT_M) & (deg <= CUT_DEG)
    t = _lm(
        n, a[ok], b[ok], [r for r, k in zip(rel, ok, strict=True) if k], cov[ok], t, robust=False
    )
    keep = np.zeros(len(pairs), bool)
    keep[np.flatnonzero(across)[ok]] = True
    link = sparse.coo_matrix((np.ones(int(ok.sum())), (a[ok], b[ok])), (n, n))
    _, label = csgraph.connected_components(link, directed=False)
    return posegraph.place(local, seg, t[:, 2], t[:, :2]), label[seg], keep


def accuracy(pose: np.ndarray, part: np.ndarray, truth: np.ndarray) -> dict:
    """pose (F, 3), part (F,), truth (F, 3) -> the largest set's share of frames and its
    frames' errors after its rigid fit (Kabsch on positions, heading by the circular mean)."""
    big = part == np.bincount(part).argmax()
    r, me, mt = align(pose[big, :2], truth[big, :2])
    xy = (pose[big, :2] - me) @ r.T + mt
    off = np.angle(np.exp(1j * (truth[big, 2] - pose[big, 2])).mean())
    m, deg = pose_error(np.c_[xy, pose[big, 2] + off], truth[big])
    q = lambda x, p: round(float(np.percentile(x, p)), 3)  # noqa: E731
    return {"placed": round(float(big.mean()), 4), "sets": int(len(np.unique(part)))} | {
        "median_m": q(m, 50),
        "p90_m": q(m, 90),
        "median_deg": q(deg, 50),
        "p90_deg": q(deg, 90),
    }


def decisions(keep: np.ndarray, across: np.ndarray, bad: np.ndarray) -> dict:
    """keep, across, bad: (E,) bool -> closures across segments kept and dropped, with each
    part's precision (1 - share wrong)."""
    drop = across & ~keep
    prec = lambda x: round(float(1 - bad[x].mean()), 4) if x.any() else None  # noqa: E731
    return {"kept": int(keep.sum()), "dropped": int(drop.sum())} | {
        "kept_precision": prec(keep),
        "dropped_precision": prec(drop),
    }


SOLVERS = {
    "ours": lambda local, seg, pairs, _: posegraph.solve(local, seg, pairs),
    "ours iters=2000": lambda local, seg, pairs, _: posegraph.solve(local, seg, pairs, iters=2000),
    "gtsam": lambda local, seg, pairs, _: gtsam_solve(local, seg, pairs),
    "gtsam from ours": lambda local, seg, pairs, ours: gtsam_solve(local, seg, pairs, ours),
}
"""name -> (local, segment, pairs, ours' poses) -> solve's (pose, part, keep)"""


def run_all(local, segment, pairs, truth) -> tuple[dict, dict]:
    """Every solver on these closures -> {name: figures}, {name: (E,) keep}."""
    across = segment[pairs[:, 0]] != segment[pairs[:, 1]]
    m, deg = pose_error(truth[pairs[:, 0]], truth[pairs[:, 1]])
    bad = (m > CLOSURE_M) | (deg > CLOSURE_DEG)
    figures, keeps, ours = {}, {}, None
    for name, solve in SOLVERS.items():
        t0 = time.perf_counter()
        pose, part, keep = solve(local, segment, pairs, ours)
        took = time.perf_counter() - t0
        ours = pose if ours is None else ours
        figures[name] = {"seconds": round(took, 2)} | accuracy(pose, part, truth)
        figures[name] |= decisions(keep, across, bad)
        keeps[name] = keep
    return figures, keeps


def inject(segment, truth, count: int, rng) -> np.ndarray:
    """(count, 2) random pairs of frames of different segments recorded more than 1 m apart."""
    fake: list[tuple[int, int]] = []
    while len(fake) < count:
        i, j = sorted(rng.integers(0, len(segment), 2).tolist())
        if segment[i] != segment[j] and np.hypot(*(truth[i, :2] - truth[j, :2])) > 1.0:
            fake.append((i, j))
    return np.asarray(fake, np.int64).reshape(-1, 2)


def table(figures: dict) -> None:
    cols = ("seconds", "placed", "median_m", "p90_m", "median_deg", "p90_deg", "kept")
    cols += ("dropped", "kept_precision", "dropped_precision")
    print(f"{'solver':<16}" + "".join(f"{c:>18}" for c in cols))
    for name, f in figures.items():
        print(f"{name:<16}" + "".join(f"{str(f[c]):>18}" for c in cols))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--data", type=Path, default=Path("data/exploration"))
    ap.add_argument("--inject", type=float, default=0.02, help="wrong closures, positive control")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("docs/results/map-solvers.json"))
    args = ap.parse_args()
    cfg = NavConfig()
    system = load_system(args.checkpoint)
    cat, cache = load_catalog(args.data), Cache(args.data)
    u = node_features(system, args.checkpoint, cache, cat)
    scorer = SCORES[cfg.score](system, system.reach_heads)
    pairs = np.asarray(graph_closures(scorer, u, cat, cache, cfg), np.int64).reshape(-1, 2)
    local, segment = catalog_odometry(cat), np.asarray(cat.segment)
    truth = np.asarray(cat.pose, np.float64)  # the answer key only
    across = segment[pairs[:, 0]] != segment[pairs[:, 1]]
    m, deg = pose_error(truth[pairs[across, 0]], truth[pairs[across, 1]])
    right = (m <= CLOSURE_M) & (deg <= CLOSURE_DEG)
    print(
        f"{args.checkpoint}: {len(truth)} frames, {len(np.unique(segment))} segments, "
        f"{len(pairs)} closures ({int(across.sum())} across segments, precision "
        f"{right.mean():.4f}; right ones' median / p90 apart {np.median(m[right]):.3f} / "
        f"{np.percentile(m[right], 90):.3f} m, {np.median(deg[right]):.1f} / "
        f"{np.percentile(deg[right], 90):.1f}°)"
    )
    out = {"command": " ".join(sys.argv), "frames": len(truth)}
    out |= {"segments": int(len(np.unique(segment))), "closures": len(pairs)}
    out |= {"across": int(across.sum()), "precision_across": round(float(right.mean()), 4)}
    out |= {"gtsam": version("gtsam"), "sigma_m": SIGMA_M, "sigma_deg": SIGMA_DEG}
    figures, keeps = run_all(local, segment, pairs, truth)
    table(figures)
    agree = {
        f"{m} / {n}": round(float((keeps[n] == keeps[m])[across].mean()), 4)
        for m in ("ours", "gtsam")
        for n in keeps
        if n != m
    }
    print("keep masks agree (share of the closures across segments):", agree)
    out |= {"solvers": figures, "agree": agree}
    # positive control: known wrong closures added
    fake = inject(segment, truth, round(args.inject * len(pairs)), np.random.default_rng(args.seed))
    both = np.concatenate([pairs, fake])
    print(f"-- positive control: {len(fake)} wrong closures (> 1 m apart) injected")
    figures, keeps = run_all(local, segment, both, truth)
    table(figures)
    dropped = {n: round(float(1 - k[len(pairs) :].mean()), 4) for n, k in keeps.items()}
    print("injected closures dropped:", dropped)
    out["control"] = {"injected": len(fake), "dropped": dropped, "solvers": figures}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
