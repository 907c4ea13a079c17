"""The `nav` agent with ``execute=map``: driving on the metric map, the graph's plan where the
map cannot say (map_drive.py has the why; round 18).

At every view: the view's best node, when sure enough (``drive_p``, on the goal's part of the
map), is a fix; the fixes of the last ``drive_window`` views give the map pose; the stop rule,
arrival and homing run as in the macro agent (stopping.py); then the action is the lattice's
that lowers the actions left to the goal's place most. A bump marks the cell ahead as not free,
the values are computed again, and the macro agent acts for the next ``drive_yield`` views: a
map pose that led into furniture is off, the graph's plan is relative to the views (dev, seed
0: the estimate 0.3-0.4 m off in a corner, and 50 bumps a trial). Without a map pose, or
where the lattice has no way on, the macro agent acts too (its plan's chunks), and the drive
takes over again at the next view with a pose.
"""

from __future__ import annotations

import numpy as np

from vaimitate.navigate.macro_agent import MacroNavAgent
from vaimitate.navigate.macros import FORWARD
from vaimitate.navigate.map_drive import FreeSpace, Lattice, MapFixes
from vaimitate.navigate.map_home import Moves, OptPose, goal_place_for


class MapNavAgent(MacroNavAgent):
    """See the module docstring."""

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        super().reset(goal, rng)
        cfg, pose, part = self.cfg, self.map_pose, self.map_part
        self.drive = MapFixes(cfg.drive_window)
        self.lattice: Lattice | None = None
        self.est: np.ndarray | None = None
        self.drove = 0  # views the drive acted at, this trial (the probe and the bench read it)
        self.driving = False  # the drive chose the last action
        self.macro_until = 0  # the macro agent acts until this view (after a bump)
        if pose is None or part is None:
            return
        self.part = int(part[self.goal_nodes[0]])
        space = FreeSpace(pose[part == self.part, :2], cfg.drive_free_m)
        self.lattice = Lattice(space, self.step_m, self.turn_deg, cfg.drive_clear_m)
        self.goal = goal_place_for(pose, part, self.goal_nodes, cfg)
        self.values = self._values()

    def _act_on(self, u: np.ndarray) -> int:
        if self.homing is not None or self.lattice is None:
            return super()._act_on(u)
        node, p = self._best(u)
        if p >= self.cfg.drive_p and self.map_part[node] == self.part:
            self.drive.add(self.views, self.odo, self.map_pose[node])
        if self.bump and self.driving and self.last == FORWARD and self.est is not None:
            self.lattice.block(self.est)  # the cell ahead of where the robot was
            self.values = self._values()
        if self.bump and self.driving:  # the map pose is off here: the graph's plan a while
            self.macro_until = self.views + self.cfg.drive_yield
        self.est = self.drive.estimate(self.views, self.odo)
        action = None
        if self.est is not None and self.views >= self.macro_until:
            action = self.lattice.action(self.values, self.est)
        self.driving = action is not None
        if action is None:
            return super()._act_on(u)
        return self._drive_view(u, node, action)

    def _plan(self, node: int, arriving: bool, start: OptPose = None, at: OptPose = None) -> Moves:
        """Homing (stopping.py), from the drive's map pose with ``drive_home`` where it has one:
        the vote of 20 views' fixes is nearer the robot than the view's best node alone (dev,
        seed 0: a median 0.125 m against 0.165 m; scripts/probes/drive_pose.py)."""
        if self.cfg.drive_home and self.est is not None and self.map_part[node] == self.part:
            start, at = self.est, self.est
        return super()._plan(node, arriving, start, at)

    def _values(self) -> np.ndarray:
        cfg = self.cfg
        return self.lattice.values(self.goal, cfg.drive_goal_m, cfg.drive_goal_deg)

    def _drive_view(self, u: np.ndarray, node: int, action: int) -> int:
        """A view the drive acts at: the macro agent's stop and arrival first, then ``action``
        or, where it is blocked here, a turn that is not."""
        if self.bump:
            self.blocked.add(self.last)
        else:
            self.blocked.clear()
        self._goal_score(u)
        self.node, self.plan, self.at = node, [node], 0  # the trace's node; the plan is stale
        self.queue, self.edges, self.advanced = [], [], False
        done = self._finish(u)
        if done is not None:
            return done
        self._log([node])
        if action in self.blocked:
            action = self._unblocked()
        self.bump, self.last, self.moving = False, action, None
        self.drove += 1
        return action
