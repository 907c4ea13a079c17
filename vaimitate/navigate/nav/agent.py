"""The `nav` agent: one loop over stages that each do one job.

Per trial (``reset``): the goal view is attached to frames of the graph (goal.py), this
trial's path costs to them are computed (topo.py), and, with a metric map, the lattice drive
is set up toward the goal's place (drive.py).

Per view (``act``), in this order:

1. dead reckoning: the last action at its nominal size (nothing where the bumper said no);
2. homing: while it runs, its next move (stop.py);
3. localise and decide who acts: with ``execute=map`` the drive, from the map pose its fixes
   give (localise.py ``MapFixes``); where it cannot say, the graph's plan (plan.py), which
   localises the view on its path;
4. on a bump: the blocked edges fail (the plan) or the cell ahead is not free (the drive);
5. stop: the stop rule, the map's veto, arrival; homing starts there (stop.py);
6. act: the drive's move, the plan's chunk, or a replayed action.

No pose is ever read. ``trace`` holds one ``TraceEntry`` a view, which diagnosis.py reads.
"""

from __future__ import annotations

from typing import TypedDict

import numpy as np

from vaimitate.config import FORWARD, NOOP, NavConfig
from vaimitate.navigate.nav.drive import MapDrive
from vaimitate.navigate.nav.goal import attach_goal
from vaimitate.navigate.nav.localise import Localiser
from vaimitate.navigate.nav.plan import GraphPlan
from vaimitate.navigate.nav.pose import dead_reckon
from vaimitate.navigate.nav.scores import HeadScore
from vaimitate.navigate.nav.stop import StopRule, turns_only
from vaimitate.navigate.nav.topo import TopoMemory, TrialCosts

STOP = -1
"""what ``act`` returns to end the trial (agents.py has the same)"""


class TraceEntry(TypedDict, total=False):
    """One view of a trial, in graph indices (diagnosis.py's schema)."""

    event: str
    """the view the trial ended (stop: the stop rule) or began homing (stop, arrive) at"""
    veto: bool
    """the map vetoed the stop rule at this view"""
    node: int | None
    """the located node (None before the first)"""
    plan: list[int]
    """the plan's next nodes from it ([] while homing)"""
    goal_nodes: list[int]
    goal_p: list[float]
    """[P(same place), P(reachable)] of the view and the goal view"""
    to_goal: float | None
    """the located node's path cost to the goal (None: no path)"""
    view_to_goal: float | None
    """the cheapest path cost of the frames the head takes for the view's place"""


class NavAgent:
    """See the module docstring. ``embed`` maps a view to its (D,) unit features."""

    def __init__(
        self,
        name: str,
        embed,
        scorer: HeadScore,
        memory: TopoMemory,
        cfg: NavConfig,
        steps: tuple[float, float],
        metric_map: tuple[np.ndarray, np.ndarray] | None,
        reads_rgb: bool = False,
    ):
        """steps: (forward_step_m, turn_step_deg); metric_map: (F, 3) map poses and (F,)
        connected sets of the frames, or None (no drive, homing, arrival or veto)."""
        self.name, self.embed, self.scorer, self.memory, self.cfg = name, embed, scorer, memory, cfg
        self.steps, self.metric_map, self.reads_rgb = steps, metric_map, reads_rgb
        self.u = memory.feats  # (F, D)
        self.where = Localiser(scorer, self.u, cfg)
        self.stop = StopRule(scorer, self.where, cfg, steps)
        self.stop.map = metric_map
        self.full_turn = max(1, round(360.0 / steps[1]))
        self.trace: list[TraceEntry] = []

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        self.u_goal = self.embed(goal)
        self.goal_nodes = attach_goal(
            self.scorer, self.u, self.memory.segment, self.u_goal, self.cfg
        )
        self.costs = TrialCosts(self.memory, self.goal_nodes)
        self.plan = GraphPlan(self.memory, self.costs, self.where, self.cfg, self.full_turn, rng)
        self.stop.reset(self.u_goal, self.goal_nodes)
        self.drive = None
        if self.metric_map is not None and self.cfg.execute == "map":
            self.drive = MapDrive(*self.metric_map, self.goal_nodes, self.cfg, *self.steps)
        self.trace = []
        self.views, self.last, self.bump = 0, NOOP, False
        self.odo = np.zeros(3)  # the agent's pose in its own frame, from its moves
        self.homing: list[int] | None = None  # the moves left homing, once begun
        self.home_move = -1

    def bumped(self) -> None:
        """The last move was blocked (called by the trial loop: the robot's bumper)."""
        self.bump = True

    def act(self, obs: np.ndarray) -> int:
        if self.views:
            self.odo = dead_reckon(self.odo, self.last, self.bump, *self.steps)
        self.views += 1
        self.last = self._act(self.embed(obs))
        return self.last

    def _act(self, u: np.ndarray) -> int:
        if self.homing is not None:
            return self._home_step(u)
        if self.drive is not None:
            node, p = self.where.best(u)
            action = self.drive.action(self.views, self.odo, node, p, self.bump, self.last)
            if action is not None:
                return self._drive_view(u, node, action)
        if self.cfg.execute == "replay":
            return self._replay_view(u)
        return self._macro_view(u)

    def _mark_blocked(self) -> None:
        plan = self.plan
        if self.bump:
            plan.blocked.add(self.last)
        else:
            plan.blocked.clear()

    def _drive_view(self, u: np.ndarray, node: int, action: int) -> int:
        self._mark_blocked()
        self.stop.score(u)
        self.plan.drop(node)
        done = self._finish(u)
        if done is not None:
            return done
        self._log([node])
        if action in self.plan.blocked:
            action = self.plan.unblocked()
        self.bump, self.plan.moving = False, None
        self.drive.drove += 1
        return action

    def _macro_view(self, u: np.ndarray) -> int:
        if self.bump:
            self.plan.bumped(u)
        self._mark_blocked()
        self.stop.score(u)
        self.plan.next_chunk(u, self.bump)
        done = self._finish(u)
        if done is not None:
            return done
        self._log(self.plan.path[: self.cfg.localise.track + 1])
        action = self.plan.macro_action(self.bump)
        self.bump = False
        return action

    def _replay_view(self, u: np.ndarray) -> int:
        plan = self.plan
        replan = self.bump or not plan.plan
        if self.bump and plan.plan:
            self.costs.fail_first_forward(plan.path)
        plan.locate(u, replan)
        self.stop.score(u)
        done = self._finish(u)
        if done is not None:
            return done
        self._log(plan.path[: self.cfg.localise.track + 1])
        action = plan.replay_action(u, self.bump, self.scorer)
        self.bump = False
        return action

    # ---- the end of a trial -----------------------------------------------------------------

    def _finish(self, u: np.ndarray) -> int | None:
        """STOP or the first move home where the stop fires or the map says the goal is here;
        None: act on."""
        if self.stop.fires(u, self.costs.to_goal):
            self._log([], "stop")
            return self._start_home(self.stop.home(u, self.drive, arriving=False) or [])
        moves = self.stop.home(u, self.drive, arriving=True)
        if moves is None:
            return None
        self._log([], "arrive")
        return self._start_home(moves)

    def _start_home(self, moves: list[int]) -> int:
        self.homing, self.bump = moves, False
        return self._next_home()

    def _home_step(self, u: np.ndarray) -> int:
        """A view while homing: after a blocked forward move only the net turn is left."""
        if self.bump and self.home_move == FORWARD:
            self.homing = turns_only(self.homing)
        self.bump = False
        self.stop.score(u)
        self._log([])
        return self._next_home()

    def _next_home(self) -> int:
        if not self.homing:
            return STOP
        self.home_move = self.homing.pop(0)
        return self.home_move

    def _log(self, plan: list[int], event: str = "") -> None:
        node, stop = self.plan.node, self.stop
        entry = TraceEntry(
            node=node,
            plan=plan,
            goal_nodes=self.goal_nodes,
            goal_p=[round(p, 3) for p in stop.goal_p],
            to_goal=None if node is None else _finite(self.costs.to_goal[node]),
            view_to_goal=_finite(stop.view_cost),
        )
        if stop.vetoed:
            entry = TraceEntry(veto=True, **entry)
        if event:
            entry = TraceEntry(event=event, **entry)
        self.trace.append(entry)
        stop.vetoed = False  # a veto marks its own view's entry only


def _finite(x: float) -> float | None:
    """A cost for trials.json: None for no path (JSON has no infinity)."""
    return float(x) if np.isfinite(x) else None
