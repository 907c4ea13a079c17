"""How a `nav` trial ends: the head's stop rule, the map's veto, arrival, and homing.

Per view, before the agent acts:

1. the stop rule: the head's P(same place) of the view and the goal view at least ``stop.p``
   on ``stop.views`` consecutive views, and a frame the head takes for the view's place
   within ``stop.hops`` path cost of a goal node. Unless the map vetoes it (``stop.veto_m``:
   the view's best frame, sure enough and on the goal's part of the map, lies farther than
   that from the goal's place: a look-alike), the agent stops, homing first where the map puts
   the goal ``stop.home_min``-``stop.home_max`` away: the head cannot tell a view 0.5 m beside
   the goal from one at it, and the map places frames to about 0.1 m;
2. else arrival: the view's best frame sure enough, the head's P(same place) of the view and
   the goal at least ``stop.arrive_goal_p``, and the map putting it within ``stop.arrive_m`` of
   the goal's place: the agent homes and stops (the trials that passed through the region).

Homing drives by dead reckoning (``homing_moves``): turn toward the goal's place, step until
within ``stop.home_tol``, turn to the goal's heading. A blocked forward move ends the approach
and only the turns to the heading remain (``turns_only``).
"""

from __future__ import annotations

import math

import numpy as np

from vaimitate.config import FORWARD, LEFT, RIGHT, NavConfig
from vaimitate.navigate.nav.drive import MapDrive
from vaimitate.navigate.nav.goal import goal_place
from vaimitate.navigate.nav.localise import Localiser
from vaimitate.navigate.nav.pose import wrap
from vaimitate.navigate.nav.scores import HeadScore

MOST_MOVES = 40
"""moves a homing may take (the turns to the heading come on top)"""


def homing_moves(
    est: np.ndarray, goal: np.ndarray, step_m: float, turn_deg: float, tol: float
) -> list[int]:
    """est, goal: (3,) map poses -> the moves from ``est`` to within ``tol`` of the goal's
    position (at most ``MOST_MOVES``), then to its heading within half a turn. The approach
    ends where no step gets nearer (within half a step, or the step the heading allows would
    not): with a ``tol`` under half a step the robot would otherwise overshoot and turn back.
    Without the last turns it ends facing the way it drove, and sees nothing like the goal."""
    x, y, yaw = (float(v) for v in est)
    turn = math.radians(turn_deg)
    moves: list[int] = []
    while len(moves) < MOST_MOVES and (d := math.hypot(goal[0] - x, goal[1] - y)) > tol:
        if d <= step_m / 2:
            break  # no step, whatever the heading, gets nearer: do not turn to face it
        bearing = wrap(math.atan2(goal[1] - y, goal[0] - x) - yaw)
        if abs(bearing) > turn / 2:
            moves.append(LEFT if bearing > 0 else RIGHT)
            yaw += turn if bearing > 0 else -turn
            continue
        nx, ny = x + step_m * math.cos(yaw), y + step_m * math.sin(yaw)
        if math.hypot(goal[0] - nx, goal[1] - ny) >= d:
            break  # the nearest this approach gets
        moves.append(FORWARD)
        x, y = nx, ny
    while abs(wrap(goal[2] - yaw)) > turn / 2:  # never cut by the cap: ending the wrong way fails
        left = wrap(goal[2] - yaw) > 0
        moves.append(LEFT if left else RIGHT)
        yaw += turn if left else -turn
    return moves


def turns_only(moves: list[int]) -> list[int]:
    """The homing moves left -> only their net turn, as turns."""
    net = sum(1 if m == LEFT else -1 if m == RIGHT else 0 for m in moves)
    return [LEFT] * net if net > 0 else [RIGHT] * -net


class StopRule:
    """One trial's stop: the goal's scores, the rule, the veto, arrival and the homing plan."""

    def __init__(
        self, scorer: HeadScore, where: Localiser, cfg: NavConfig, steps: tuple[float, float]
    ):
        """steps: (forward_step_m, turn_step_deg), the robot's moves."""
        self.scorer, self.where, self.cfg, self.steps = scorer, where, cfg, steps
        self.map: tuple[np.ndarray, np.ndarray] | None = None  # (F, 3) poses, (F,) parts

    def reset(self, u_goal: np.ndarray, goal_nodes: list[int]) -> None:
        self.u_goal, self.goal_nodes = u_goal, goal_nodes
        self.hits = 0  # consecutive views past ``stop.p``
        self.goal_p = (0.0, 0.0)  # P(same place), P(reachable) of the last view and the goal
        self.view_cost = float("inf")  # the cheapest path cost from the view's place's frames
        self.vetoed = False  # the map vetoed this view's stop (for the trace)
        self.goal = None if self.map is None else goal_place(*self.map, goal_nodes)

    def score(self, view: np.ndarray) -> None:
        """Score the view (D,) against the goal view (for the rule and the trace)."""
        ui, ug = view[None], self.u_goal[None]
        self.goal_p = (
            float(self.scorer.near(ui, ug).max()),
            float(self.scorer.reach(ui, ug).max()),
        )
        self.hits = self.hits + 1 if self.goal_p[0] >= self.cfg.stop.p else 0

    def fires(self, view: np.ndarray, to_goal: np.ndarray) -> bool:
        """The stop rule passes at this view and the map does not veto it."""
        same = self.where.same_place(view)
        self.view_cost = float(to_goal[same].min()) if len(same) else float("inf")
        s = self.cfg.stop
        return self.hits >= s.views and self.view_cost <= s.hops and not self._veto(view)

    def _veto(self, view: np.ndarray) -> bool:
        if self.cfg.stop.veto_m <= 0 or self.map is None:
            return False
        pose, part = self.map
        node, p = self.where.best(view)
        if p < self.cfg.same_p or part[node] != part[self.goal_nodes[0]]:
            return False
        self.vetoed = bool(np.hypot(*(self.goal[:2] - pose[node, :2])) > self.cfg.stop.veto_m)
        return self.vetoed

    def home(self, view: np.ndarray, drive: MapDrive | None, arriving: bool) -> list[int] | None:
        """The moves home on the map from the drive's map pose (the view's best frame's where
        it has none), or None: no homing. After the stop (``arriving`` False) only where the
        goal's place is ``stop.home_min``-``stop.home_max`` away; on arrival (True) only where
        the view's best frame is sure enough, the goal view scores ``stop.arrive_goal_p`` and
        the place is within ``stop.arrive_m``."""
        s = self.cfg.stop
        if self.map is None or (arriving and s.arrive_m <= 0):
            return None
        pose, part = self.map
        node, p = self.where.best(view)
        if arriving and (p < self.cfg.same_p or self.goal_p[0] < s.arrive_goal_p):
            return None
        if part[node] != part[self.goal_nodes[0]]:
            return None
        est = drive.pose_at(node) if drive is not None else None
        at = pose[node] if est is None else est
        dist = float(np.hypot(*(self.goal[:2] - at[:2])))
        near = dist <= s.arrive_m if arriving else s.home_min < dist < s.home_max
        step_m, turn_deg = self.steps
        return homing_moves(at, self.goal, step_m, turn_deg, s.home_tol) if near else None
