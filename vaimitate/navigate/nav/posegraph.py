"""A metric map of the exploration from the robot's own odometry and the graph's loop closures.

No pose is read. Inside a segment every recorded action moved the robot by its nominal step
(a segment ends at a bump), so integrating them (learn/odometry.py) places each frame exactly
in its segment's own frame: a segment is a rigid chain. A loop closure says two frames of
different segments show the same place (about 0.15 m and a few degrees apart, and wrong about
1 % of the time). Solving for one rigid transform per segment (heading φ, offset t) so that the
closures' frames coincide gives every frame a pose in one frame per connected set of segments:
pose-graph SLAM's back end, with the segments as its rigid bodies.

1. headings: a closure (i in segment a, j in b) asks φ_b − φ_a = θ_i − θ_j. All of them
   together are an angular synchronisation problem, solved by power iteration on the complex
   matrix of e^{i(θ_i − θ_j)} (the leading eigenvector's phases);
2. offsets: with the headings fixed, t_b − t_a = R(φ_a) p_i − R(φ_b) p_j is linear: sparse least
   squares;
3. iteratively reweighted (``rounds``): each closure is weighted by a Cauchy kernel of how far
   apart the last solution leaves its two frames (``scale_m``), so a wrong closure, far off,
   stops pulling; at the end a closure more than ``cut_m`` or ``cut_deg`` off is dropped and
   the rest solved once more. A hard cut at the first round dropped every closure where one
   wrong one had bent the first solution (tests/test_posegraph.py).

The closures the map drops are mostly wrong (seed 0: 404 of 50,000, 82 % of them more than
0.5 m or 45° apart by the recorded poses), so ``checked`` also serves the planner's graph
(``nav.map_check``): geometric verification, as a SLAM back end's outlier rejection.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from scipy.sparse.linalg import lsqr


def _headings(
    n: int, a: np.ndarray, b: np.ndarray, rel: np.ndarray, weight: np.ndarray, iters: int
) -> np.ndarray:
    """(n,) segment headings φ with φ_b − φ_a ≈ rel for each edge (a, b): power iteration on
    W + d I (W[b, a] = weight e^{i rel}, Hermitian), started from zeros' phases."""
    w = weight * np.exp(1j * rel)
    mat = sparse.coo_matrix(
        (np.r_[w, np.conj(w)], (np.r_[b, a], np.r_[a, b])), shape=(n, n)
    ).tocsr()
    degree = np.asarray(abs(mat).sum(1)).ravel()
    z = np.ones(n, np.complex128)
    for _ in range(iters):
        z = mat @ z + degree * z
        z = z / np.maximum(np.abs(z), 1e-12)
    return np.angle(z)


def _offsets(n: int, a, b, phi, pi, pj, weight) -> np.ndarray:
    """(n, 2) segment offsets t with t_b − t_a ≈ R(φ_a) p_i − R(φ_b) p_j (weighted least
    squares)."""

    def rot(angle: np.ndarray, p: np.ndarray) -> np.ndarray:
        c, s = np.cos(angle), np.sin(angle)
        return np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]], 1)

    w = np.sqrt(weight)
    rhs = (rot(phi[a], pi) - rot(phi[b], pj)) * w[:, None]  # (E, 2)
    e = len(a)
    rows = np.r_[np.arange(e), np.arange(e)]
    mat = sparse.csr_matrix((np.r_[w, -w], (rows, np.r_[b, a])), shape=(e, n))
    # x and y separate; min-norm solutions fix each connected set's free offset
    return np.stack([lsqr(mat, rhs[:, k], atol=1e-10, btol=1e-10)[0] for k in range(2)], 1)


def solve(
    local: np.ndarray,
    segment: np.ndarray,
    pairs: np.ndarray,
    scale_m: float = 0.15,
    cut_m: float = 0.5,
    cut_deg: float = 45.0,
    rounds: int = 6,
    iters: int = 200,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """local: (F, 3) each frame in its segment's frame (``segment_odometry``), segment: (F,),
    pairs: (E, 2) loop closures -> (F, 3) every frame's [x, y, yaw] in its connected set's frame,
    (F,) the set's id (poses of two sets are not comparable) and (E,) bool, the closures the
    solution keeps (within ``cut_m`` and ``cut_deg``)."""
    _, seg = np.unique(segment, return_inverse=True)
    n = int(seg.max()) + 1
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    across = seg[pairs[:, 0]] != seg[pairs[:, 1]]  # a closure inside one segment fixes nothing
    i, j = pairs[across, 0], pairs[across, 1]
    a, b = seg[i], seg[j]
    weight = np.ones(len(i))
    for _ in range(rounds):
        phi = _headings(n, a, b, local[i, 2] - local[j, 2], weight, iters)
        t = _offsets(n, a, b, phi, local[i, :2], local[j, :2], weight)
        pose = place(local, seg, phi, t)
        d = np.hypot(*(pose[i, :2] - pose[j, :2]).T)
        weight = 1.0 / (1.0 + (d / scale_m) ** 2)
    turn = np.degrees(np.abs((pose[i, 2] - pose[j, 2] + np.pi) % (2 * np.pi) - np.pi))
    ok = (d <= cut_m) & (turn <= cut_deg)
    # a last solve on the kept closures alone: a dropped one's small weight still pulled
    phi = _headings(n, a, b, local[i, 2] - local[j, 2], ok.astype(float), iters)
    pose = place(local, seg, phi, _offsets(n, a, b, phi, local[i, :2], local[j, :2], ok * 1.0))
    keep = np.zeros(len(pairs), bool)
    keep[np.flatnonzero(across)[ok]] = True
    link = sparse.coo_matrix((np.ones(int(ok.sum())), (a[ok], b[ok])), (n, n))
    _, label = csgraph.connected_components(link, directed=False)
    return pose, label[seg], keep


def checked(segment: np.ndarray, pairs: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """segment: (F,), pairs: (E, 2) closures, keep: (E,) ``solve``'s verdict -> (E,) bool, the
    closures a planner may trust: those the map kept, and those within one segment (the map
    cannot test them: a segment is rigid, and such a closure is a return within it)."""
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    return keep | (segment[pairs[:, 0]] == segment[pairs[:, 1]])


def place(local: np.ndarray, seg: np.ndarray, phi: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(F, 3) local poses moved by their segment's (φ, t)."""
    c, s = np.cos(phi[seg]), np.sin(phi[seg])
    x = c * local[:, 0] - s * local[:, 1] + t[seg, 0]
    y = s * local[:, 0] + c * local[:, 1] + t[seg, 1]
    return np.stack([x, y, local[:, 2] + phi[seg]], 1)
