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


SCORES: dict[str, Callable[..., HeadScore | FeatureScore]] = {
    "head": HeadScore,
    "feature": FeatureScore,
}
"""nav.score -> the class"""
