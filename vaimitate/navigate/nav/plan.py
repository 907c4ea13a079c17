"""The graph's plan: the committed path to the goal's nodes, and the actions along it.

The plan is a cheapest path on this trial's costs (topo.py ``TrialCosts``) from the node the
view is located at (localise.py). It acts where the map drive cannot (no map pose yet, or a
bump just now), and alone under ``execute=macro`` or ``execute=replay``:

- macro (``macro_action``): the plan's recorded actions up to its ``drive.chunk``-th forward
  move, every run of turns between two moves reduced to its net turn, run without localising
  in between. A turn moves nothing, so its view cannot tell a plan was wrong, and agents that
  re-localised at every turn spun in place for 100+ steps on dev;
- replay (``replay_action``): the plan's recorded actions as they are, ``drive.chunk`` at a
  time, localising at every view (the ablation).

After a bump every forward edge out of a frame the head takes for the bumped view's place costs
``FAILED`` this trial (``bumped``): one failed edge per bump let the next plan try the same
wall from another segment's frame (dev: 118 bumps in one trial).
"""

from __future__ import annotations

import numpy as np

from vaimitate.config import FORWARD, LEFT, RIGHT, NavConfig
from vaimitate.navigate.nav.localise import Localiser
from vaimitate.navigate.nav.scores import HeadScore
from vaimitate.navigate.nav.topo import TopoMemory, TrialCosts

PLAN_HOPS = 300
"""the committed plan's length bound (the longest dev path is under 100 nodes)"""
WAYPOINT, WAYPOINT_P = 6, 0.6
"""replay's turn after a bump heads for the farthest of the plan's next ``WAYPOINT`` nodes that
the head marks reachable with at least ``WAYPOINT_P``"""


def net_turn(turns: int, full_turn: int) -> list[int]:
    """Net right turns (negative: left) -> the fewest turn actions with that effect."""
    turns %= full_turn
    if turns > full_turn // 2:
        turns -= full_turn
    return [RIGHT] * turns if turns > 0 else [LEFT] * (-turns)


class GraphPlan:
    """One trial's plan: where on it the robot is, and what it does next."""

    def __init__(
        self,
        memory: TopoMemory,
        costs: TrialCosts,
        where: Localiser,
        cfg: NavConfig,
        full_turn: int,
        rng: np.random.Generator,
    ):
        """full_turn: turns of one kind in a circle (360 / turn_step_deg)."""
        self.memory, self.costs, self.where, self.cfg = memory, costs, where, cfg
        self.full_turn, self.rng = full_turn, rng
        self.node: int | None = None  # the located node
        self.plan: list[int] = []  # the committed path, node first, until the next replan
        self.at = 0  # the located node's index in it
        self.advanced = False  # the last action was the plan's next move ...
        self.expect = 0  # ... so the robot should be at plan[expect]
        self.queue: list[int] = []  # the chunk's actions left
        self.edges: list[int | None] = []  # each queued action's forward edge (None: a turn)
        self.moving: int | None = None  # the forward edge the last action followed
        self.blocked: set[int] = set()  # actions blocked at this pose (cleared by a real move)

    @property
    def path(self) -> list[int]:
        """The rest of the committed plan, from the located node on."""
        return self.plan[self.at :]

    def locate(self, view: np.ndarray, replan: bool) -> None:
        """Set ``node`` and ``at``: along the plan from where the last action should have led
        (one node back when it was not the plan's), or a new plan from the view's best frame."""
        lo = None
        if not replan:  # an action along the plan's next edge moved the robot: no step back
            lo = min(self.expect, len(self.plan) - 1) if self.advanced else max(0, self.at - 1)
        node, at = self.where.locate(view, self.costs.to_goal, self.plan, lo)
        if at is None:
            self.costs.replanned_from(node)
            self.plan, at = self.costs.walk(node, PLAN_HOPS), 0
        self.node, self.at = node, at

    def drop(self, node: int) -> None:
        """The drive acts at this view: the plan is stale; the next one starts afresh."""
        self.node, self.plan, self.at = node, [node], 0
        self.queue, self.edges, self.advanced = [], [], False

    def bumped(self, view: np.ndarray) -> None:
        """The last move was blocked at this view: its forward edges fail, the chunk goes."""
        blocked = [self.moving] if self.moving is not None else []
        for node in self.where.same_place(view):
            e = self.costs.edge(int(node), int(node) + 1)
            if e is not None and self.memory.label[e] == FORWARD:
                blocked.append(e)
        self.costs.fail(blocked)
        self.queue = []

    def next_chunk(self, view: np.ndarray, bumped: bool) -> None:
        """macro: localise and take the next chunk when the last one is done."""
        if not self.queue:
            self.locate(view, bumped or not self.plan or not self.advanced)
            self.queue, self.edges, end = self._chunk(self.path)
            self.advanced, self.expect = bool(self.queue), self.at + end

    def macro_action(self, bumped: bool) -> int:
        """The chunk's next action (a random turn where there is no path: look again)."""
        if self.queue:
            action, self.moving = self.queue.pop(0), self.edges.pop(0)
        else:
            action, self.moving = int(self.rng.integers(1, 3)), None
        if action in self.blocked or (bumped and action == FORWARD):
            action, self.moving, self.queue, self.edges = self.unblocked(), None, [], []
        return action

    def unblocked(self) -> int:
        """A random turn not blocked at this pose (forward if both are): against furniture a
        turn one way can be blocked too, and a plan that began with it repeated it until the
        trial ended (dev: 110 steps in one pose)."""
        turns = [a for a in (RIGHT, LEFT) if a not in self.blocked]
        if not turns:
            return FORWARD if FORWARD not in self.blocked else int(self.rng.integers(1, 3))
        return turns[int(self.rng.integers(0, len(turns)))]

    def _chunk(self, path: list[int]) -> tuple[list[int], list[int | None], int]:
        """(actions, the forward edge of each (None for a turn), index in ``path`` of the node
        the last forward move reaches)."""
        actions: list[int] = []
        edges: list[int | None] = []
        turns, end, moves = 0, 0, 0
        for k, e, label in self.costs.moves(path):
            if label in (RIGHT, LEFT):
                turns += 1 if label == RIGHT else -1
            elif label == FORWARD:
                spin = net_turn(turns, self.full_turn)
                actions += spin + [FORWARD]
                edges += [None] * len(spin) + [e]
                turns, end, moves = 0, k + 1, moves + 1
                if moves >= self.cfg.drive.chunk:
                    break
        else:
            spin = net_turn(turns, self.full_turn)
            actions += spin
            edges += [None] * len(spin)
            end = len(path) - 1 if spin or actions else end
        return actions, edges, end

    def replay_action(self, view: np.ndarray, bumped: bool, scorer: HeadScore) -> int:
        """replay: the plan's next recorded action, the queue refilled after a bump; after a
        bump a forward move becomes the local controller's better turn toward the waypoint."""
        if not self.queue or bumped:
            self.queue = [a for _, _, a in self.costs.moves(self.path)][: self.cfg.drive.chunk]
        action = self.queue.pop(0) if self.queue else int(self.rng.integers(0, 3))
        if bumped and action == FORWARD:  # pushing on would be blocked again
            logits = scorer.action(view[None], self.where.u[self._waypoint(view, scorer)][None])
            action = RIGHT if logits[0][RIGHT] >= logits[0][LEFT] else LEFT
        step = self.costs.next_move(self.path)
        self.advanced = step is not None and step[1] == action
        self.expect = self.at + step[0] if self.advanced else self.at
        return action

    def _waypoint(self, view: np.ndarray, scorer: HeadScore) -> int:
        ahead = self.path[1 : WAYPOINT + 1]
        if not ahead:
            return self.path[0]
        p = scorer.reach(np.repeat(view[None], len(ahead), 0), self.where.u[ahead])
        ok = np.flatnonzero(p >= WAYPOINT_P)
        return int(ahead[int(ok[-1]) if len(ok) else 0])
