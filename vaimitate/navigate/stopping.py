"""How a `nav` trial ends: the head's stop rule, then homing on the metric map.

A mixin of ``NavAgent`` (nav_agent.py), kept apart so the agent's file holds planning and
acting only. It reads the agent's ``cfg``, ``scorer``, ``u`` (node features), ``u_goal``,
``goal_nodes``, ``to_goal`` / ``to_stop`` (path costs to the goal's nodes), ``node``, the metric
map (``map_pose``, ``map_part``: None without one) and its ``_matches`` and ``_log``.

Per view, before the agent acts (``_finish``):

1. the stop rule (``_at_goal``): the head's score of the view and the goal (``stop_score``,
   ``stop_against``) at least ``stop_p`` on ``stop_steps`` consecutive views, and the view near
   a goal node on the graph (``stop_where``, ``stop_hops``). When it passes, the agent homes on
   the map if the map puts the goal ``map_home_min``-``map_home_max`` away (round 8), then stops;
   with ``map_veto_m`` > 0 (round 16) it does not stop where the map puts the view's best node
   farther than that from the goal (``_veto``: a look-alike), and drives on;
2. else, with ``arrive_m`` > 0 (round 9), arrival on the map (``_arrival``): the view's best
   node sure enough (``arrive_p``, ``arrive_goal_p``) and within ``arrive_m`` of the goal's
   place on the map; the agent homes from there and stops. With ``arrive_confirm`` > 0 (round
   10) an earlier confident match, carried forward by the agent's dead reckoning (``odo``,
   NavAgent.act), must also land within ``arrive_confirm_m`` of that node; with
   ``arrive_fuse`` (round 11) the homing starts from the mean of that node's pose and the
   confirming fixes' carried poses.

While homing (``_home_step``) the views are only scored for the trace; a blocked forward move
ends the approach, and the robot only turns to the goal's heading, then STOPs (round 22:
before, it stopped at once, facing the way it drove). The moves themselves are map_home.py's.
"""

from __future__ import annotations

import numpy as np

from vaimitate.learn.odometry import FORWARD
from vaimitate.navigate.agents import STOP
from vaimitate.navigate.map_home import (
    Moves,
    OptPose,
    carry,
    goal_place_for,
    mean_pose,
    plan_home,
    turns_only,
)

STOP_SCORES = ("near", "reach")
"""nav.stop_score -> the index in ``goal_p``"""


class Stopping:
    """See the module docstring (a mixin: the attributes it reads are NavAgent's)."""

    def _finish(self, u: np.ndarray) -> int | None:
        """STOP or the first move home, where the stop rule passes or the map says the goal is
        already near; None: drive on."""
        if self._at_goal(u) and not self._veto(u):
            self._log([], "stop")
            return self._stop(u)
        moves = self._arrival(u)
        if moves is None:
            return None
        self._log([], "arrive")
        return self._start_home(moves)

    def _best(self, u: np.ndarray) -> tuple[int, float]:
        """The view's best node (P(same place) among its ``localise`` nearest) and that P."""
        found, p = self._matches(u)
        b = int(np.argmax(p))
        return int(found[b]), float(p[b])

    def _veto(self, u: np.ndarray) -> bool:
        """``map_veto_m`` > 0: True where the map puts the view's best node, sure enough
        (``arrive_p``) and on the goal's part, farther than ``map_veto_m`` from the goal's
        place: the stop rule fired at a look-alike, so the agent drives on."""
        cfg, pose, part = self.cfg, self.map_pose, self.map_part
        if cfg.map_veto_m <= 0 or pose is None or part is None:
            return False
        node, p = self._best(u)
        if p < cfg.arrive_p or part[node] != part[self.goal_nodes[0]]:
            return False
        goal = goal_place_for(pose, part, self.goal_nodes, cfg)
        self.vetoed = bool(np.hypot(*(goal[:2] - pose[node, :2])) > cfg.map_veto_m)
        return self.vetoed

    def _homing(self, u: np.ndarray) -> list[int]:
        """Where the stop rule passed: the moves home on the map from the view's best node
        (none without a map, or outside ``map_home_min``-``map_home_max``)."""
        if self.map_pose is None or self.map_part is None:
            return []
        node, _ = self._best(u)
        return self._plan(node, arriving=False) or []

    def _arrival(self, u: np.ndarray) -> list[int] | None:
        """The moves home when the view's best node is sure enough (``arrive_p``, and the
        goal's score ``arrive_goal_p`` unless the robot has not moved on for ``arrive_stuck``
        views) and the map puts it within ``arrive_m`` of the goal; None: not arrived."""
        cfg = self.cfg
        if cfg.arrive_m <= 0 or self.map_pose is None:
            return None
        node, p = self._best(u)
        if p < cfg.arrive_p:
            return None
        fixes = self._confirming(node)
        # after the check: a fix for the views to come (a view must not confirm itself)
        self.fixes.append((self.views, self.odo.copy(), node))
        # nav.arrive_stuck: turning in place this long, the map alone may say "here"
        stuck = 0 < cfg.arrive_stuck <= self.still
        if (self.goal_p[0] < cfg.arrive_goal_p and not stuck) or fixes is None:
            return None
        start = mean_pose([self.map_pose[node], *fixes]) if cfg.arrive_fuse else None
        return self._plan(node, arriving=True, start=start)

    def _confirming(self, node: int) -> list[np.ndarray] | None:
        """``arrive_confirm`` > 0: the fixes of the last ``arrive_confirm`` views on ``node``'s
        part of the map which, carried forward by the moves since, land within
        ``arrive_confirm_m`` of it, as (3,) map poses, newest first; None: no such fix, not
        confirmed ([] when off)."""
        cfg, pose, part = self.cfg, self.map_pose, self.map_part
        if cfg.arrive_confirm <= 0:
            return []
        found = []
        for view, odo, fix in reversed(self.fixes):
            if view < self.views - cfg.arrive_confirm:
                break
            if part[fix] == part[node]:
                at = carry(pose[fix], odo, self.odo)
                if np.hypot(*(at[:2] - pose[node, :2])) <= cfg.arrive_confirm_m:
                    found.append(at)
        return found or None

    def _plan(self, node: int, arriving: bool, start: OptPose = None, at: OptPose = None) -> Moves:
        return plan_home(
            self.map_pose,
            self.map_part,
            node,
            self.goal_nodes,
            self.cfg,
            self.step_m,
            self.turn_deg,
            arriving,
            start,
            at,
        )

    def _start_home(self, moves: list[int]) -> int:
        self.homing, self.bump = moves, False
        return self._next_home()

    def _stop(self, u: np.ndarray) -> int:
        """The stop rule passed at view u: STOP, or the first move home on the map."""
        return self._start_home(self._homing(u))

    def _home_step(self, u: np.ndarray) -> int:
        """A view while homing: the next move, or STOP when none is left; after a blocked
        forward move only the net turn of the moves left (the view is scored for the trace)."""
        if self.bump and self.home_move == FORWARD:  # no nearer: still turn to the heading
            self.homing = turns_only(self.homing)
        self.bump = False
        self._goal_score(u)
        self._log([])
        return self._next_home()

    def _next_home(self) -> int:
        if not self.homing:
            return STOP
        self.home_move = self.homing.pop(0)
        return self.home_move

    def _goal_score(self, u: np.ndarray) -> bool:
        """Score the view against the goal (kept for the stop and the trace); True when the
        stop's score passes ``stop_p`` (``hits`` counts the consecutive views it does)."""
        ug = self.u_goal[None]
        if self.cfg.stop_against == "nodes":  # the goal view and the frames it attached to
            ug = np.concatenate([ug, self.u[self.goal_nodes]])
        ui = np.repeat(u[None], len(ug), 0)
        self.goal_p = (
            float(self.scorer.near(ui, ug).max()),
            float(self.scorer.reach(ui, ug).max()),
        )
        passed = self.goal_p[STOP_SCORES.index(self.cfg.stop_score)] >= self.cfg.stop_p
        self.hits = self.hits + 1 if passed else 0
        return passed

    def _at_goal(self, u: np.ndarray) -> bool:
        """The stop rule: ``stop_steps`` views in a row past ``stop_p``, and near a goal node:
        the located node (``stop_where=node``) or any of the view's ``localise`` nearest frames
        that the head takes for the same place (``view``) at most ``stop_hops`` from one."""
        found, p = self._matches(u)
        same = found[p >= self.cfg.closure_p]
        self.view_cost = float(self.to_goal[same].min()) if len(same) else float("inf")
        # nav.stop_nodes: the hop test near the best goal nodes only (the trace keeps view_cost)
        to = self.to_goal if self.to_stop is None else self.to_stop
        view = self.view_cost if to is self.to_goal else float(to[same].min(initial=np.inf))
        cost = view if self.cfg.stop_where == "view" else to[self.node]
        if self.hits < self.cfg.stop_steps or cost > self.cfg.stop_hops:
            return False
        if self.cfg.stop_offset_m > 0:  # where the plan says the goal node is, from here
            x, y, _ = self._walker.offset(self.node, to, self.step_m, self.turn_deg)
            return bool(np.hypot(x, y) <= self.cfg.stop_offset_m)
        return True
