"""The stop threshold: when is φ(current) close enough to φ(goal) to stop? (docs/design.md)

The agent stops when ``unit_distance(φ(current), φ(goal)) < threshold``. The threshold is fitted
on validation frame pairs labelled "near" (the agent should stop) or "far" (it should not).
``PAIR_LABELS`` names how pairs are labelled:

- ``pose`` (default): every pair of frames in a validation batch, across its windows; near when
  the two poses are within ``stop_m`` and ``stop_deg`` (the evaluation's success region), far
  otherwise. This asks the question the agent faces: "am I where the goal view was taken?";
- ``pose-across``: as ``pose``, but only pairs of two different windows, identical views
  left out (a window's own frames are the easiest near pairs, and no test goal is in the
  agent's window);
- ``odometry``: pairs of one window labelled by where the robot was, integrating the
  window's actions (learn/odometry.py): near within ``stop_m`` and ``stop_deg``. No pose is
  read, so the agent's stop is calibrated on what the agent knows;
- ``steps``: within a window, near = 1 step apart, far = more than ``FAR_MIN_GAP`` steps apart.
  It needs no poses but is a poor label: a blocked move or a no-op repeats a view, so some "far"
  pairs are the same place, and frames 1 step apart are the easiest near pairs there are. For
  Ours-C-N its cut (0.016) let 6 % of the within-window pose-near pairs under it, and no agent
  ever stopped (README).

``STOP_RULES`` names how the cut is chosen from the labelled pairs:

- ``far-rate`` (default): the largest threshold with at most ``rate`` of the far pairs under it.
  The agent tests the rule at every one of up to 150 steps, so what matters is the false-stop
  rate per step. Youden's cut (step labels) let 27-37 % of far pairs under it for Ours-C-* and
  those agents stopped within a few steps of their spawn points (README);
- ``youden``: maximises Youden's J = TPR(near) − FPR(far), the shares of near and far pairs
  under it (one decision, not a sequence of them).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import Tensor

from vaimitate.learn.odometry import env_steps, window_odometry

MAX_FAR_PAIRS = 65_536
"""``pose`` labels keep at most this many far pairs per batch (an even stride over them), so a
large batch does not hold B²(T+1)² distances; near pairs are few and all kept"""
NEAR_MAX_GAP = 1
"""near pairs: frames 1..NEAR_MAX_GAP steps apart (gap 0, a frame with itself, tells nothing)"""
FAR_MIN_GAP = 10
"""far pairs: frames more than FAR_MIN_GAP steps apart"""
IDENTICAL = 1e-2
"""``pose-across``: pairs of views closer than this unit distance are the same image (a no-op
or a repeated frame), left out; two different views of the room are never this close"""


class Calibration(NamedTuple):
    threshold: float
    """stop when the unit distance is below this"""
    near_under: float
    """share of near pairs under the threshold (TPR)"""
    far_under: float
    """share of far pairs under the threshold (FPR)"""


def unit_distance(a: Tensor, b: Tensor) -> Tensor:
    """a, b: (..., D) -> (...): ‖a/‖a‖ − b/‖b‖‖ (in [0, 2]), in float32."""
    a = F.normalize(a.float(), dim=-1)
    b = F.normalize(b.float(), dim=-1)
    return (a - b).norm(dim=-1)


def _pair_distances(phi: Tensor) -> Tensor:
    """phi: (..., N, D) -> (..., N, N) unit distances of every pair."""
    unit = F.normalize(phi.float(), dim=-1)
    cos = unit @ unit.transpose(-1, -2)
    return (2.0 - 2.0 * cos).clamp(min=0).sqrt()  # ‖u − v‖² = 2 − 2 uᵀv for unit vectors


def step_pairs(
    phi: Tensor, pose: Tensor, near_m: float = 0.0, near_deg: float = 0.0
) -> tuple[Tensor, Tensor]:
    """phi: (B, T+1, D), pose: unused -> (near (n,), far (m,)) distances by step gap.

    Near: 1..``NEAR_MAX_GAP`` steps apart, far: more than ``FAR_MIN_GAP``; pairs never cross
    windows, so a window needs more than ``FAR_MIN_GAP + 1`` frames for far pairs.
    """
    dist = _pair_distances(phi)  # (B, T+1, T+1)
    steps = torch.arange(phi.shape[1], device=phi.device)
    gap = steps[None, :] - steps[:, None]  # (T+1, T+1), j − i; upper triangle counts each pair once
    near = (gap >= 1) & (gap <= NEAR_MAX_GAP)
    far = gap > FAR_MIN_GAP
    return dist[:, near].flatten(), dist[:, far].flatten()


ROUNDING = 1e-4
"""metres or degrees: the robot's moves are multiples of 0.1 m and 15 degrees, so pairs lie
exactly on the 0.5 m and 45 degree bounds, and float rounding put 7 % of a window's pairs on
one side by the recorded poses and on the other by the integrated actions
(scripts/probes/stop_labels.py)"""


def within(apart_m: Tensor, apart_deg: Tensor, near_m: float, near_deg: float) -> Tensor:
    """Near: within ``near_m`` and ``near_deg``, bounds included as the evaluator's success
    region includes them (``ROUNDING``)."""
    return (apart_m <= near_m + ROUNDING) & (apart_deg <= near_deg + ROUNDING)


def _apart(a: Tensor, b: Tensor) -> tuple[Tensor, Tensor]:
    """a, b: (..., 3) x, y, yaw -> (...) metres apart and (...) headings apart in degrees,
    wrapped to [0, 180]."""
    turn = a[..., 2] - b[..., 2]
    return (a[..., :2] - b[..., :2]).norm(dim=-1), torch.rad2deg(
        torch.atan2(turn.sin(), turn.cos()).abs()
    )


def _batch_pairs(
    phi: Tensor, pose: Tensor, near_m: float, near_deg: float, across: bool
) -> tuple[Tensor, Tensor]:
    """phi: (B, T+1, D), pose: (B, T+1, 3) -> (P,) unit distances of the batch's frame pairs
    (each once; only pairs of two different windows when ``across``) and (P,) bool: near by
    pose (closer than ``near_m`` and ``near_deg``)."""
    b, n = phi.shape[:2]
    phi, pose = phi.flatten(0, 1), pose.flatten(0, 1).to(phi.device).float()  # (N, D), (N, 3)
    i, j = torch.triu_indices(len(phi), len(phi), 1, device=phi.device)  # each pair once
    if across:
        window = torch.arange(b, device=phi.device).repeat_interleave(n)  # (N,)
        keep = window[i] != window[j]
        i, j = i[keep], j[keep]
    apart_m, apart_deg = _apart(pose[i], pose[j])
    return _pair_distances(phi)[i, j], within(apart_m, apart_deg, near_m, near_deg)


def _few(far: Tensor) -> Tensor:
    """At most about ``MAX_FAR_PAIRS`` far distances, an even stride over them."""
    stride = max(1, -(-far.numel() // MAX_FAR_PAIRS))  # ceil; 1 for the default 16 x 21 frames
    return far[::stride]


def pose_pairs(
    phi: Tensor, pose: Tensor, near_m: float = 0.5, near_deg: float = 45.0
) -> tuple[Tensor, Tensor]:
    """phi: (B, T+1, D), pose: (B, T+1, 3) x, y, yaw -> (near (n,), far (m,)) distances.

    Every pair of the batch's B(T+1) frames, across windows: near when the positions are less
    than ``near_m`` apart and the headings less than ``near_deg``, far otherwise.
    """
    dist, is_near = _batch_pairs(phi, pose, near_m, near_deg, across=False)
    return dist[is_near], _few(dist[~is_near])


def across_pairs(
    phi: Tensor, pose: Tensor, near_m: float = 0.5, near_deg: float = 45.0
) -> tuple[Tensor, Tensor]:
    """``pose_pairs`` of two different windows only, identical views (unit distance 0: a no-op
    or a repeated frame) left out. phi: (B, T+1, D), pose: (B, T+1, 3) -> (near, far).

    Why: two frames of one window are the easiest near pairs there are, and a test goal is
    never in the window the agent starts in."""
    dist, is_near = _batch_pairs(phi, pose, near_m, near_deg, across=True)
    # identical views: 2 - 2cos in float32 leaves them about 3e-4 apart, never exactly 0
    seen = dist > IDENTICAL
    return dist[is_near & seen], _few(dist[~is_near & seen])


def odometry_pairs(
    phi: Tensor, odo: Tensor, near_m: float = 0.5, near_deg: float = 45.0
) -> tuple[Tensor, Tensor]:
    """phi: (B, T+1, D), odo: (B, T+1, 3) each window's own odometry (``window_odometry``:
    its actions integrated, no pose read) -> (near, far): the pairs of one window 1+ steps
    apart, near when the robot was within ``near_m`` and ``near_deg`` at both frames.

    Pose-free: what the agent knows of its own motion labels the pairs. A window is one
    segment (a bump ends a segment), so every action moved by its nominal step."""
    dist = _pair_distances(phi)  # (B, T+1, T+1)
    odo = odo.to(phi.device).float()
    apart_m, apart_deg = _apart(odo[:, :, None], odo[:, None])  # (B, T+1, T+1) each
    steps = torch.arange(phi.shape[1], device=phi.device)
    later = (steps[None, :] - steps[:, None]) >= 1  # (T+1, T+1): each pair once, never i = i
    is_near = within(apart_m, apart_deg, near_m, near_deg)
    return dist[is_near & later], dist[~is_near & later]


PAIR_LABELS: dict[str, Callable[[Tensor, Tensor, float, float], tuple[Tensor, Tensor]]] = {
    "pose": pose_pairs,
    "pose-across": across_pairs,
    "odometry": odometry_pairs,
    "steps": step_pairs,
}
"""fit's ``stop_pairs``: how validation frame pairs are labelled near and far (``odometry``
is handed each window's odometry in place of its poses: ``labelled_pairs``)"""


def labelled_pairs(
    how: str,
    phi: Tensor,
    pose: Tensor,
    action: Tensor,
    env: dict | None,
    near_m: float,
    near_deg: float,
) -> tuple[Tensor, Tensor]:
    """phi: (B, T+1, D), pose: (B, T+1, 3), action: (B, T) of a batch of windows -> (near,
    far) distances by the labelling ``how`` (``PAIR_LABELS``); ``odometry`` reads the windows'
    actions integrated with ``env``'s step sizes instead of their poses."""
    where = window_odometry(action, *env_steps(env)) if how == "odometry" else pose
    return PAIR_LABELS[how](phi, where, near_m, near_deg)


def gather_1d(
    parts: list[Tensor],
    all_gather: Callable[[Tensor], Tensor],
    world: int,
    device: torch.device | str = "cpu",
) -> Tensor:
    """This rank's 1-D tensors and every other rank's, concatenated; lengths may differ by rank.

    ``all_gather`` is ``LightningModule.all_gather``: (n,) -> (world, n) with equal n on every
    rank, so each rank pads to the longest and the padding is cut off again.
    """
    local = torch.cat(parts) if parts else torch.zeros(0, device=device)
    if world <= 1:
        return local
    counts = all_gather(torch.tensor([local.numel()], device=local.device)).flatten()  # (world,)
    longest = int(counts.max())
    if longest == 0:
        return local
    padded = torch.zeros(longest, device=local.device, dtype=local.dtype)
    padded[: local.numel()] = local
    everyone = all_gather(padded)  # (world, longest)
    return torch.cat([everyone[r, : int(n)] for r, n in enumerate(counts)])


def _rates(near: Tensor, far: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """The observed distances sorted, with the shares of near and far pairs at or under each
    (TPR, FPR), and which of them are real cuts (the last of a run of equal distances: all of a
    run fall on one side of any threshold). All (n + m,)."""
    values = torch.cat([near, far]).double()
    is_near = torch.cat([torch.ones_like(near), torch.zeros_like(far)]).double()
    order = torch.argsort(values, stable=True)
    values, is_near = values[order], is_near[order]
    tpr = is_near.cumsum(0) / near.numel()  # share of near pairs <= values[i]
    fpr = (1 - is_near).cumsum(0) / far.numel()
    last_of_run = torch.ones_like(values, dtype=torch.bool)
    last_of_run[:-1] = values[1:] != values[:-1]
    return values, tpr, fpr, last_of_run


def _cut(values: Tensor, tpr: Tensor, fpr: Tensor, best: int) -> Calibration:
    """The threshold midway between candidate ``best`` and the next larger distance, so
    "< threshold" counts exactly the pairs at or under the candidate."""
    upper = values[best + 1] if best + 1 < values.numel() else values[best] + 1e-6
    return Calibration(
        threshold=float((values[best] + upper) / 2),
        near_under=float(tpr[best]),
        far_under=float(fpr[best]),
    )


def youden_threshold(near: Tensor, far: Tensor, rate: float = 0.0) -> Calibration | None:
    """near: (n,), far: (m,) distances -> the threshold maximising TPR − FPR, or None if empty.

    ``rate`` is unused (the signature is shared with ``far_rate_threshold``).
    """
    if near.numel() == 0 or far.numel() == 0:
        return None
    values, tpr, fpr, last_of_run = _rates(near, far)
    j = torch.where(last_of_run, tpr - fpr, torch.full_like(tpr, -torch.inf))
    return _cut(values, tpr, fpr, int(torch.argmax(j)))


def far_rate_threshold(near: Tensor, far: Tensor, rate: float = 0.01) -> Calibration | None:
    """near: (n,), far: (m,) distances -> the largest threshold with a share of at most ``rate``
    of the far pairs under it, or None if empty. If even the smallest distance is a far pair
    over budget, the threshold sits under every distance (the agent never stops)."""
    if near.numel() == 0 or far.numel() == 0:
        return None
    values, tpr, fpr, last_of_run = _rates(near, far)
    allowed = torch.nonzero(last_of_run & (fpr <= rate + 1e-12)).flatten()
    if allowed.numel() == 0:
        return Calibration(threshold=float(values[0]) / 2, near_under=0.0, far_under=0.0)
    return _cut(values, tpr, fpr, int(allowed[-1]))


STOP_RULES: dict[str, Callable[[Tensor, Tensor, float], Calibration | None]] = {
    "far-rate": far_rate_threshold,
    "youden": youden_threshold,
}
