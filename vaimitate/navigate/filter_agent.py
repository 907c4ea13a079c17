"""The `nav` agent with ``localiser=filter``: a belief over the graph, actions by its vote.

The graph, the goal attachment, the stop rule and the failed-edge bookkeeping are the tracking
agent's (nav_agent.py). What changes is how the agent knows where it is and how it acts:

- where: the histogram filter of belief.py, predicted with every action taken and updated
  with every view; the located node (for the stop rule and the trace) is the most believed;
- how: each of the ``vote`` most believed nodes votes, with its belief, for the first action
  of its cheapest path to the goal (QMDP's most-likely-action vote: an agent unsure whether it
  is at A or at its look-alike B acts as both would, weighted). The action with the most belief
  is taken. A turn is reversed only when the reverse has ``REVERSE_MARGIN`` times the belief:
  a split belief otherwise turns left and right in place;
- after a bump: the forward edges the voters proposed are marked failed (this trial), the
  costs are recomputed, and the belief does not move.

No pose is read; ``trace`` has the tracking agent's format (the most believed node and its
plan), so diagnosis.py explains these trials alike.
"""

from __future__ import annotations

import numpy as np

from vaimitate.navigate.belief import MOVES, BeliefFilter, first_actions
from vaimitate.navigate.nav_agent import FORWARD, NavAgent

REVERSE_MARGIN = 2.0
"""a turn opposite to the last one needs this many times the belief of carrying on"""
OPPOSITE = {1: 2, 2: 1}


class FilterNavAgent(NavAgent):
    """See the module docstring."""

    def _setup(self) -> None:
        cfg = self.cfg
        self.filter = BeliefFilter(
            self.memory,
            cfg.filter_spread,
            cfg.filter_stay,
            cfg.filter_floor,
            cfg.filter_reseed,
            cfg.filter_top,
        )

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        super().reset(goal, rng)
        self.filter.reset()
        self.last: int | None = None
        self.proposed: list[int] = []  # forward edges the last vote followed
        self.routed: tuple[np.ndarray, np.ndarray] | None = None  # voters -> their next node

    def _act(self, obs: np.ndarray) -> int:
        u = self._unit(obs)
        if self.homing is not None:  # stopped: homing on the map, then STOP
            return self._home_step(u)
        if self.last is not None:
            self.filter.predict(self.last, moved=not self.bump, routed=self.routed)
        if self.bump:
            self._fail(self.proposed)
        self.filter.update(self.scorer.near, u)
        nodes, weight = self.filter.best(self.cfg.vote)
        self.node = int(nodes[0])
        self.plan, self.at = self._walk(self.node, self.cfg.track), 0
        self._goal_score(u)
        done = self._finish(u)
        if done is not None:
            return done
        self._log(self.plan)
        action = self._vote(nodes, weight)
        self.bump, self.last = False, action
        return action

    def _vote(self, nodes: np.ndarray, weight: np.ndarray) -> int:
        votes = np.zeros(len(MOVES))
        edges: dict[int, list[tuple[int, int]]] = {a: [] for a in MOVES}
        steps = first_actions(self.memory, self.cost, self.to_goal, nodes)
        for node, w, step in zip(nodes, weight, steps, strict=True):
            if step is not None:
                votes[step[0]] += w
                edges[step[0]].append((int(node), step[1]))
        if self.bump:
            votes[FORWARD] = 0.0  # pushing on would be blocked again
        if votes.sum() <= 0:
            action = int(self.rng.integers(1, 3))  # no believed node has a path: look around
        else:
            action = int(np.argmax(votes))
            back = OPPOSITE.get(self.last) if self.last is not None else None
            if action == back and votes[back] < REVERSE_MARGIN * votes[self.last]:
                action = self.last
        chosen = edges[action]
        self.proposed = [e for _, e in chosen] if action == FORWARD else []
        self.routed = (
            np.asarray([n for n, _ in chosen], np.int64),
            self.cost.indices[np.asarray([e for _, e in chosen], np.int64)],
        )
        return action
