"""What the `nav` stack asks of a pair of views, behind one interface (``SCORES``).

``near(u_i, u_j)``: P(the same place); ``reach(u_i, u_j)``: P(j is a few actions from i);
``action(u_i, u_j)``: the local controller's first-action logits. u are unit features (N, D),
i the current view (or the earlier frame), j the target.

- ``HeadScore``: the checkpoint's reachability head and local controller (learn/reach.py).
- ``FeatureScore``: the ablation without the head: unit feature distance against the
  checkpoint's calibrated stop threshold t (P = a steep logistic of t - d, and of 1.5 t - d for
  "reachable"). It keeps the local controller: the ablation removes one stage, the scores.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from vaimitate.config import ConfigError
from vaimitate.learn.system import VARSystem
from vaimitate.models.reach import PairHeads

Array = np.ndarray


def _t(x: Array) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(x, np.float32))


class HeadScore:
    """Scores from the reachability head; the controller from the local controller."""

    def __init__(self, system: VARSystem, heads: PairHeads):
        self.system, self.heads = system, heads

    @torch.no_grad()
    def _probs(self, ui: Array, uj: Array) -> Array:
        return self.heads.reach(_t(ui), _t(uj)).float().softmax(-1).numpy()  # (N, 4)

    def near(self, ui: Array, uj: Array) -> Array:
        """(N, D), (N, D) -> (N,) P(gap bin 0)."""
        return self._probs(ui, uj)[:, 0]

    def reach(self, ui: Array, uj: Array) -> Array:
        """(N, D), (N, D) -> (N,) P(gap bins 0-1)."""
        return self._probs(ui, uj)[:, :2].sum(1)

    @torch.no_grad()
    def action(self, ui: Array, uj: Array) -> Array:
        """(N, D), (N, D) -> (N, 4) logits of the first action from i toward j."""
        return self.heads.controller(_t(ui), _t(uj)).float().numpy()

    def over(self, u: Array) -> FramePairs:
        """Both-ways scores of pairs among the frames u (F, D), by index (the graph's closures)."""
        return HeadPairs(self.heads, u)


def both_ways(score: Callable[[Array, Array], Array], ui: Array, uj: Array) -> Array:
    """The mean of score(i, j) and score(j, i): a closure has no order."""
    return 0.5 * (score(ui, uj) + score(uj, ui))


class FramePairs:
    """Both-ways scores of pairs of frames by index: the mean of score(i, j) and score(j, i),
    since a closure has no order. The plain path calls the scorer on the pair's features."""

    def __init__(self, scorer: HeadScore, u: Array):
        self.scorer, self.u = scorer, u

    def near(self, i: Array, j: Array) -> Array:
        """(N,), (N,) frame indices -> (N,) P(the same place), both orders averaged."""
        return both_ways(self.scorer.near, self.u[i], self.u[j])

    def reach(self, i: Array, j: Array) -> Array:
        """(N,), (N,) frame indices -> (N,) P(reachable), both orders averaged."""
        return both_ways(self.scorer.reach, self.u[i], self.u[j])

    def near_reach(self, i: Array, j: Array) -> tuple[Array, Array]:
        """(N,), (N,) frame indices -> (N,) ``near`` and (N,) ``reach`` of the same pairs."""
        return self.near(i, j), self.reach(i, j)


class HeadPairs(FramePairs):
    """The reach head on pairs by index, both orders at once. Its first layer reads
    [u_i, u_j, u_i * u_j, |u_i - u_j|]: the parts of u_i and u_j alone are computed once per
    frame (F x H), and the symmetric half once per pair for both orders. That is 2.5x fewer
    multiply-adds than two calls on the features; the graph build scores about a million pairs
    (bench/bench_nav.py). The sums round differently from the plain path, by about 1e-7."""

    BATCH = 65536

    def __init__(self, heads: PairHeads, u: Array):
        self.x = _t(u)
        first, d = heads.reach.net[0], self.x.shape[1]
        with torch.no_grad():
            self.as_i = self.x @ first.weight[:, :d].T  # (F, H): u's part as the first frame
            self.as_j = self.x @ first.weight[:, d : 2 * d].T  # (F, H): as the second
        self.sym, self.bias, self.rest = first.weight[:, 2 * d :], first.bias, heads.reach.net[1:]

    @torch.no_grad()
    def _probs(self, i: Array, j: Array) -> torch.Tensor:
        """-> (N, 4) gap-bin probabilities of (i, j) and of (j, i), averaged."""
        ti, tj = torch.from_numpy(np.asarray(i)), torch.from_numpy(np.asarray(j))
        ui, uj = self.x[ti], self.x[tj]
        sym = torch.addmm(self.bias, torch.cat([ui * uj, (ui - uj).abs()], -1), self.sym.T)
        pre = torch.cat([sym + self.as_i[ti] + self.as_j[tj], sym + self.as_i[tj] + self.as_j[ti]])
        p = self.rest(pre).float().softmax(-1)
        return 0.5 * (p[: len(ti)] + p[len(ti) :])

    def _upto(self, i: Array, j: Array, upto: int) -> Array:
        """(N, upto + 1) P(gap bin <= b) for b = 0..upto, in batches: bounded memory however
        many pairs."""
        out = [
            self._probs(i[lo : lo + self.BATCH], j[lo : lo + self.BATCH])[:, : upto + 1].cumsum(1)
            for lo in range(0, len(i), self.BATCH)
        ]
        return torch.cat(out).numpy() if out else np.zeros((0, upto + 1), np.float32)

    def near(self, i: Array, j: Array) -> Array:
        return self._upto(i, j, 0)[:, 0]

    def reach(self, i: Array, j: Array) -> Array:
        return self._upto(i, j, 1)[:, 1]

    def near_reach(self, i: Array, j: Array) -> tuple[Array, Array]:
        """Both from one pass: they are gap bin 0 and bins 0-1 of the same probabilities."""
        upto = self._upto(i, j, 1)
        return upto[:, 0], upto[:, 1]


class FeatureScore(HeadScore):
    """Scores from unit feature distance (see the module docstring)."""

    SHARPNESS = 0.03
    """logistic scale in unit distance: P goes from 0.27 to 0.73 over 2 * 0.03"""

    def __init__(self, system: VARSystem, heads: PairHeads):
        if heads.encoder is not None:  # the threshold was calibrated on φ, not on these
            raise ConfigError(
                "nav.score=feature needs a checkpoint whose reach stage read φ: "
                "fit --stage reach --set reach.encoder=features"
            )
        super().__init__(system, heads)
        self.threshold = float(system.stop_threshold)

    def _p(self, ui: Array, uj: Array, cut: float) -> Array:
        d = np.linalg.norm(np.asarray(ui) - np.asarray(uj), axis=-1)
        return 1.0 / (1.0 + np.exp(-(cut - d) / self.SHARPNESS))

    def near(self, ui: Array, uj: Array) -> Array:
        return self._p(ui, uj, self.threshold)

    def reach(self, ui: Array, uj: Array) -> Array:
        return self._p(ui, uj, 1.5 * self.threshold)

    def over(self, u: Array) -> FramePairs:
        return FramePairs(self, u)


SCORES: dict[str, Callable[..., HeadScore | FeatureScore]] = {
    "head": HeadScore,
    "feature": FeatureScore,
}
"""nav.score -> the class"""
