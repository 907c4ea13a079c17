"""Where the robot is: its view's node on the graph, and its pose on the metric map.

- ``Localiser.matches``: the view's ``localise.nearest`` nearest frames in feature space and
  the head's P(same place) of each, searched once per view (localising, the stop, the veto,
  arrival and a bump's edges all ask).
- ``Localiser.locate``: the node along the committed plan (``localise.track`` nodes from where
  the last action should have led) unless a frame elsewhere scores ``localise.margin`` more;
  then the best frame overall. Replanning at every view flipped between two plans on dev and
  the robot turned left and right in place.
- ``MapFixes``: the map pose. Every view whose best frame is sure enough (``same_p``) is a
  fix; the fixes of the last ``drive.window`` views, carried forward by the agent's dead
  reckoning (pose.py), vote: their median, then the mean of those near it. A look-alike is one
  outlier among them.
"""

from __future__ import annotations

import numpy as np

from vaimitate.config import NavConfig
from vaimitate.navigate.nav.pose import carry, circular_mean
from vaimitate.navigate.nav.scores import HeadScore
from vaimitate.navigate.nav.topo import top_k

INLIER_M = 0.3
"""fixes farther than this from their median are outliers (look-alikes)"""


class Localiser:
    """The view's matches among the F frames u (F, D) and its node on a plan."""

    def __init__(self, scorer: HeadScore, u: np.ndarray, cfg: NavConfig):
        self.scorer, self.u, self.cfg = scorer, u, cfg
        self._view: np.ndarray | None = None
        self._match: tuple[np.ndarray, np.ndarray] = (np.zeros(0, np.int64), np.zeros(0))

    def matches(self, view: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """view: (D,) -> (K,) its nearest frames and (K,) P(same place) of each."""
        if self._view is not view:
            found = top_k(self.u @ view, self.cfg.localise.nearest)
            p = self.scorer.near(np.repeat(view[None], len(found), 0), self.u[found])
            self._view, self._match = view, (found, p)
        return self._match

    def best(self, view: np.ndarray) -> tuple[int, float]:
        """The view's best frame and its P(same place)."""
        found, p = self.matches(view)
        b = int(np.argmax(p))
        return int(found[b]), float(p[b])

    def same_place(self, view: np.ndarray) -> np.ndarray:
        """The frames the head takes for the view's place (P >= ``same_p``)."""
        found, p = self.matches(view)
        return found[p >= self.cfg.same_p]

    def locate(
        self, view: np.ndarray, to_goal: np.ndarray, plan: list[int], lo: int | None
    ) -> tuple[int, int | None]:
        """-> (node, its index in ``plan``) when tracking along ``plan[lo:]`` holds, else
        (the best frame with a path to the goal, None): the caller replans from it. ``lo``
        None: replan whatever the plan says (a bump, no plan)."""
        found, p = self.matches(view)
        # a node without a path to the goal is no use to plan from: the best one with a path
        p = np.where(np.isfinite(to_goal[found]), p, p - 1.0)
        if lo is not None:
            window = plan[lo : lo + self.cfg.localise.track + 1]
            q = self.scorer.near(np.repeat(view[None], len(window), 0), self.u[window])
            if q.max() >= p.max() - self.cfg.localise.margin:
                at = lo + int(np.argmax(q))
                return plan[at], at
        # the best match, not the cheapest of the near-best: that bias picked nodes 50° off
        return int(found[int(np.argmax(p))]), None


class MapFixes:
    """The map pose from the views' fixes carried forward by dead reckoning."""

    def __init__(self, window: int):
        self.window = window
        self.fixes: list[tuple[int, np.ndarray, np.ndarray]] = []  # (view, odo then, map pose)

    def add(self, view: int, odo: np.ndarray, pose: np.ndarray) -> None:
        self.fixes.append((view, odo.copy(), np.asarray(pose, np.float64)))

    def estimate(self, view: int, odo: np.ndarray) -> np.ndarray | None:
        """(3,) the map pose now, None without a fix in the last ``window`` views."""
        # views only move on: a fix out of the window now is out of it for good
        self.fixes = [f for f in self.fixes if f[0] > view - self.window]
        if not self.fixes:
            return None
        at = np.array([carry(pose, then, odo) for _, then, pose in self.fixes])
        mid = np.median(at[:, :2], axis=0)
        keep = np.hypot(*(at[:, :2] - mid).T) <= INLIER_M
        at = at[keep] if keep.any() else at
        return np.r_[at[:, :2].mean(0), circular_mean(at[:, 2])]
