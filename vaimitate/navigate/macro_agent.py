"""The `nav` agent with ``execute=macro``: the plan run in chunks, turns cancelled, no
re-localising between turns.

A chunk is the plan's recorded actions up to its ``replay``-th forward move, each run of turns
between two moves reduced to its net turn (macros.py). The agent runs it without looking
where it is, then re-localises along the plan (the tracking agent's ``_localise``) and takes
the next chunk. Why: on dev, the agents that re-localised at every view spun in place for
100+ steps (the "spun in place" cause). At one place, the nodes of different segments have
path costs 20+ apart (closures are sparse), and each turn's view found another segment's node
whose plan turned back. A turn moves nothing, so its view cannot tell a plan was wrong; a
forward move's can.

Each view still scores the goal (the stop rule runs at every view). After a bump every
forward edge out of a node the head takes for the bumped view's place is marked failed
(``_fail_blocked``) and the chunk is dropped. ``home`` > 0 switches to the local controller
toward the goal view near the goal (``_home``; off by default: no gain on dev).
"""

from __future__ import annotations

import numpy as np

from vaimitate.navigate.macros import net_turn
from vaimitate.navigate.nav_agent import FORWARD, NavAgent, mean_probs


class MacroNavAgent(NavAgent):
    """See the module docstring."""

    def _setup(self) -> None:
        self.full_turn = max(1, round(360.0 / self.turn_deg))  # turns of one kind in a circle

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        super().reset(goal, rng)
        self.edges: list[int | None] = []  # each queued action's forward edge (None: a turn)
        self.moving: int | None = None  # the forward edge the last action followed
        self.last_home = -1  # the last action homing on the goal took
        self.blocked: set[int] = set()  # actions blocked at this pose (cleared by a real move)
        self.last = -1  # the last action taken

    def _act(self, obs: np.ndarray) -> int:
        return self._act_on(self._unit(obs))

    def _act_on(self, u: np.ndarray) -> int:
        """The action at the view whose unit features are ``u``."""
        if self.homing is not None:
            return self._home_step(u)
        if self.bump:
            self._fail_blocked(u)
            self.queue = []
            self.blocked.add(self.last)
        else:
            self.blocked.clear()
        self._goal_score(u)
        if not self.queue:
            self._localise(u, self.bump or not self.plan or not self.advanced)
            self.queue, self.edges, end = self._macro(self.path)
            self.advanced, self.expect = bool(self.queue), self.at + end
        done = self._finish(u)
        if done is not None:
            return done
        self._log(self.path[: self.cfg.track + 1])
        if self.cfg.home > 0 and self.to_goal[self.node] <= self.cfg.home:
            action, self.moving = self._home(u), None
            self.queue, self.edges = [], []  # closed loop: localise again at the next view
        elif self.queue:
            action, self.moving = self.queue.pop(0), self.edges.pop(0)
        else:  # no path from here: turn and look again
            action, self.moving = int(self.rng.integers(1, 3)), None
        if action in self.blocked or (self.bump and action == FORWARD):
            action, self.moving, self.queue, self.edges = self._unblocked(), None, [], []
        self.bump, self.last = False, action
        return action

    def _unblocked(self) -> int:
        """A random turn not blocked at this pose (forward if both are). Why: at some poses
        against furniture a turn one way is blocked too (the wheels touch), and a plan that
        began with that turn repeated it until the trial ended (dev: 110 steps in one pose)."""
        turns = [a for a in (1, 2) if a not in self.blocked]
        if not turns:
            return FORWARD if FORWARD not in self.blocked else int(self.rng.integers(1, 3))
        return turns[int(self.rng.integers(0, len(turns)))]

    def _home(self, u: np.ndarray) -> int:
        """The local controller's movement action toward the goal view and its nodes (the
        mean of its distributions; the controller was trained on goals 1-4 actions away, which
        is where ``home`` sends it). A turn is not reversed at once: the closed mode, with one
        target at a time, flipped between left and right on dev."""
        targets = np.concatenate([self.u_goal[None], self.u[self.goal_nodes]])
        probs = mean_probs(self.scorer.action(np.repeat(u[None], len(targets), 0), targets))
        action = int(np.argmax(probs))
        if {action, self.last_home} == {1, 2}:  # the reverse of the last homing turn
            action = FORWARD if probs[FORWARD] >= probs[action] / 2 else self.last_home
        self.last_home = action
        return action

    def _macro(self, path: list[int]) -> tuple[list[int], list[int | None], int]:
        """(actions, the forward edge of each (None for a turn), index in ``path`` of the node
        the last forward move reaches): the chunk ``act`` runs."""
        actions: list[int] = []
        edges: list[int | None] = []
        turns, end, moves = 0, 0, 0
        for k, e, label in self._moves(path):
            if label in (1, 2):
                turns += 1 if label == 1 else -1
            elif label == FORWARD:
                spin = net_turn(turns, self.full_turn)
                actions += spin + [FORWARD]
                edges += [None] * len(spin) + [e]
                turns, end, moves = 0, k + 1, moves + 1
                if moves >= self.cfg.replay:
                    break
        else:
            spin = net_turn(turns, self.full_turn)
            actions += spin
            edges += [None] * len(spin)
            end = len(path) - 1 if spin or actions else end
        return actions, edges, end

    def _fail_blocked(self, u: np.ndarray) -> None:
        """After a bump (u: the view it bumped at, the robot did not move): every forward edge
        out of a node the head takes for the same place as the view costs FAILED this trial,
        the edge the agent followed first. One failed edge per bump let the next plan try the
        same wall from another segment's node (dev: 118 bumps in one trial)."""
        found, p = self._matches(u)
        blocked = [self.moving] if self.moving is not None else []
        for node in found[p >= self.cfg.closure_p]:
            e = self._edge(int(node), int(node) + 1)
            if e is not None and self.memory.label[e] == FORWARD:
                blocked.append(e)
        self._fail(blocked)
