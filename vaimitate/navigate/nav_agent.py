"""The `nav` agent (issue 9): plan on a graph of the exploration, re-localise at every view.

Per trial: the goal view is attached to up to ``goal_nodes`` nodes (navigate/goal.py), and every
node gets its path cost to the nearest of them (Dijkstra over the reversed graph, once).

Per view:
1. re-localise along the committed plan: the best-scored (P(same place)) of its next ``track``
   nodes from where the last action should have led (from one node back when the action was
   not the plan's), unless the best of the view's ``localise`` nearest frames scores
   ``local_margin`` more; then, or when there is no plan, or after a bump, it replans from that
   best frame. A node it replans from a third time gets dearer edges (``LOOP_PENALTY``): on
   dev the agent otherwise cycled between two plans;
2. end the trial where the stop rule passes or the metric map says the goal is near, homing
   on the map first (stopping.py: the rule, the map's homing and arrival);
3. act (``execute``): closed, the local controller's best movement action, averaged over the
   plan's nodes up to the waypoint (the farthest of the next ``waypoint`` that the head marks
   reachable), or the inverse model toward the next node (``controller=inverse``); edge, the
   located node's next recorded action; replay, the plan's recorded actions, ``replay`` at a
   time, open loop.

After a blocked move (the bumper, as the explorer had) the plan's first forward edge is marked
failed (``_fail``, plan_edges.py: cost ``FAILED`` for this trial, the costs recomputed), and a
forward action is swapped for the controller's better turn. No pose is ever read; ``trace``
(node indices only, in the format diagnosis.py reads) lets the evaluator explain a trial.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from vaimitate.config import NOOP, NavConfig
from vaimitate.learn.odometry import env_steps
from vaimitate.learn.reach_stage import embed, reads_rgb
from vaimitate.learn.system import VARSystem
from vaimitate.navigate.agents import _tensor, method_name
from vaimitate.navigate.goal import attach_goal
from vaimitate.navigate.map_home import dead_reckon
from vaimitate.navigate.memory import TopoMemory, top_k
from vaimitate.navigate.plan_edges import FORWARD, PlanEdges
from vaimitate.navigate.scores import HeadScore
from vaimitate.navigate.stopping import Stopping
from vaimitate.sim.camera import to_model_view

PLAN_HOPS = 300
"""the committed plan's length bound (the longest dev path is under 100 nodes)"""
LOOP_PENALTY = 5.0
"""added to a node's edges each time the agent replans from it a third time or more"""


class NavAgent(PlanEdges, Stopping):
    """See the module docstring."""

    def __init__(
        self,
        system: VARSystem,
        scorer: HeadScore,
        graph: TopoMemory,
        cfg: NavConfig,
        phi: np.ndarray | None = None,
    ):
        """phi: (F, D) the nodes' φ (needed by ``controller=inverse`` only)."""
        self.system, self.scorer, self.memory, self.cfg = system, scorer, graph, cfg
        # the stack on its own pixel encoder reads nothing of the checkpoint's φ: say so
        pixels = scorer.heads.encoder is not None
        self.reads_rgb = reads_rgb(scorer.heads)  # the trial loop then hands it RGB views
        tag = "(rgb)" if self.reads_rgb else "(pixels)" if pixels else ""
        self.name = f"{method_name(system)}+nav{tag}"
        self.u = graph.feats  # (F, D) unit features of the nodes
        self.phi = phi
        self.trace: list[dict] = []
        self.cost = graph.cost.copy()
        self.step_m, self.turn_deg = env_steps(system.env)  # the recorded moves' size
        # the exploration's metric map (nav.map_home_max > 0; make_nav_agent sets them)
        self.map_pose: np.ndarray | None = None  # (F, 3)
        self.map_part: np.ndarray | None = None  # (F,) its connected sets
        self._setup()

    def _setup(self) -> None:
        """What a variant builds once beside the graph (macro_agent.py, filter_agent.py)."""

    # ---- per trial ------------------------------------------------------------------------

    def reset(self, goal: np.ndarray, rng: np.random.Generator) -> None:
        self.u_goal = self._unit(goal)
        self.goal_nodes = attach_goal(self.scorer, self.u, self.memory, self.u_goal, self.cfg)
        self.cost = self.memory.cost.copy()  # failed edges are this trial's only
        self._costs()
        self.rng, self.trace = rng, []
        self.node: int | None = None
        self.plan: list[int] = []  # the committed path, node first, until the next replan
        self.at = 0  # the located node's index in it
        self.visits: dict[int, int] = {}  # replans from each node, this trial
        self.advanced = False  # the last action was the plan's next move ...
        self.expect = 0  # ... so the robot should be at plan[expect]
        self.hits, self.bump, self.queue = 0, False, []
        self.vetoed = False  # the map vetoed this view's stop (nav.map_veto_m; for the trace)
        self.goal_p = (0.0, 0.0)  # P(same place), P(reachable) of the last view and the goal
        self.view_cost = float("inf")  # the cheapest path cost from the view's same-place nodes
        self._matched: np.ndarray | None = None  # the view ``_match`` was searched for
        self.homing: list[int] | None = None  # the moves left homing on the map, once stopped
        self.home_move = -1  # the last of them taken
        # dead reckoning (arrival's confirming fixes, nav.arrive_confirm): the agent's pose in
        # its own frame from the nominal size of its moves, and the views' confident matches
        self.views, self.last_action, self.odo = 0, NOOP, np.zeros(3)
        self.still = 0  # views since the last forward move that went through
        self.fixes: list[tuple[int, np.ndarray, int]] = []  # (view, odo then, best node)

    def bumped(self) -> None:
        """The last move was blocked (called by the trial loop)."""
        self.bump = True

    @property
    def path(self) -> list[int]:
        """The rest of the committed plan, from the located node on."""
        return self.plan[self.at :]

    # ---- per view -------------------------------------------------------------------------

    def act(self, obs: np.ndarray) -> int:
        """The action at this view (``_act``, the variant's), after the dead reckoning of the
        last one (``odo``: its nominal size; nothing where the bumper said it was blocked)."""
        if self.views:
            self.odo = dead_reckon(
                self.odo, self.last_action, self.bump, self.step_m, self.turn_deg
            )
            self.still = still_after(self.still, self.last_action, self.bump)
        self.views += 1
        self.last_action = self._act(obs)
        return self.last_action

    def _act(self, obs: np.ndarray) -> int:
        u = self._unit(obs)
        if self.homing is not None:
            return self._home_step(u)
        replan = self.bump or not self.plan
        if self.bump and self.plan:
            self._fail_first_forward(self.plan[self.at :])
        self._localise(u, replan)
        self._goal_score(u)
        done = self._finish(u)
        if done is not None:
            return done
        self._log(self.path[: self.cfg.track + 1])
        action = self._choose(u)
        if self.bump and action == FORWARD:  # pushing on would be blocked again
            logits = self.scorer.action(u[None], self.u[self._waypoint(u)][None])[0]
            action = 1 if logits[1] >= logits[2] else 2
        self.bump = False
        step = self._next_move(self.path)
        self.advanced = step is not None and step[1] == action
        self.expect = self.at + step[0] if self.advanced else self.at
        return action

    def _choose(self, u: np.ndarray) -> int:
        if self.cfg.execute == "replay":
            if not self.queue or self.bump:
                self.queue = self._recorded(self.path)[: self.cfg.replay]
            if self.queue:
                return self.queue.pop(0)
            return int(self.rng.integers(0, 3))
        if len(self.path) < 2:  # no path from here: turn and look again
            return int(self.rng.integers(1, 3))
        if self.cfg.execute == "edge":  # the located node's next recorded action, every view
            step = self._next_move(self.path)
            return step[1] if step else int(self.rng.integers(1, 3))
        if self.cfg.controller == "inverse":  # g(φ, φ_next): trained on consecutive frames
            with torch.no_grad():
                phi_next = torch.from_numpy(self.phi[self.path[1]])[None]
                logits = self.system.inverse(self.phi_view, phi_next).float().numpy()
            targets = [self.path[1]]
        else:
            targets = self._targets(u)
            logits = self.scorer.action(np.repeat(u[None], len(targets), 0), self.u[targets])
        # the mean of the controller's distributions toward every reachable node up to the
        # waypoint: one target a few turns ahead is a coin flip between left and right (dev
        # episode A oscillated), the path's nodes together agree
        return int(np.argmax(mean_probs(logits)))

    # ---- parts ----------------------------------------------------------------------------

    def _unit(self, view: np.ndarray) -> np.ndarray:
        """view: (42, 42) uint8 (or (84, 84, 3), ``reads_rgb``) -> (D,) the unit features the
        heads read (φ/‖φ‖, or the reach stage's pixel embedding); keeps φ for the inverse
        controller (only it reads φ on a pixel checkpoint)."""
        pixels = self.scorer.heads.encoder
        if pixels is None or self.cfg.controller == "inverse":
            grey = to_model_view(view[None])[0] if self.reads_rgb else view
            self.phi_view = self.system.encode(_tensor(grey)).float()  # (1, D)
        if pixels is not None:
            return embed(pixels, view[None])[0]
        return F.normalize(self.phi_view, dim=-1)[0].cpu().numpy()

    def _matches(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The view's ``localise`` nearest nodes and the head's P(same place) of each, searched
        once per view (localising, the stop and a bump's edges all ask)."""
        if self._matched is not u:
            found = top_k(self.u @ u, self.cfg.localise)
            p = self.scorer.near(np.repeat(u[None], len(found), 0), self.u[found])
            self._matched, self._match = u, (found, p)
        return self._match

    def _localise(self, u: np.ndarray, replan: bool) -> None:
        """Set ``node`` (and ``at``, its index in ``plan``), replanning when it is off the plan."""
        cfg = self.cfg
        found, p = self._matches(u)
        # a node without a path to the goal is no use to plan from: the best one with a path
        p = np.where(np.isfinite(self.to_goal[found]), p, p - 1.0)
        if not replan:
            # tracking along the committed plan (a step back allowed): replanning at every view
            # flipped between two plans on dev and the robot turned left and right in place
            # an action along the plan's next edge moved the robot there: no step back (turning
            # in place, the views before the turn matched as well and the agent spun)
            lo = min(self.expect, len(self.plan) - 1) if self.advanced else max(0, self.at - 1)
            window = self.plan[lo : lo + cfg.track + 1]
            q = self.scorer.near(np.repeat(u[None], len(window), 0), self.u[window])
            if q.max() >= p.max() - cfg.local_margin:
                self.at = lo + int(np.argmax(q))
                self.node = self.plan[self.at]
                return
        # the best match, not the cheapest of the near-best: that bias picked nodes 50° off
        self.node = int(found[int(np.argmax(p))])
        self.visits[self.node] = self.visits.get(self.node, 0) + 1
        if self.visits[self.node] > 2:
            # planned from here twice and back again: a loop (dev: a right turn, a closure, a
            # left turn). Its edges cost more, so the next plan leaves by another way
            lo, hi = self.cost.indptr[self.node], self.cost.indptr[self.node + 1]
            self.cost.data[lo:hi] += LOOP_PENALTY
            self._costs()
        self.plan, self.at = self._walk(self.node, PLAN_HOPS), 0

    def _targets(self, u: np.ndarray) -> list[int]:
        """The path's nodes up to the waypoint (the farthest of the next ``waypoint`` nodes
        that the head marks reachable; the next node if none is), nearest first."""
        ahead = self.path[1 : self.cfg.waypoint + 1]
        if not ahead:
            return [self.path[0]]
        p = self.scorer.reach(np.repeat(u[None], len(ahead), 0), self.u[ahead])
        ok = np.flatnonzero(p >= self.cfg.waypoint_p)
        last = int(ok[-1]) if len(ok) else 0
        return [int(n) for n in ahead[: last + 1]]

    def _waypoint(self, u: np.ndarray) -> int:
        return self._targets(u)[-1]

    def _log(self, plan: list[int], event: str = "") -> None:
        """One trace entry a view; ``event`` (stop, arrive) marks the view the trial ended or
        began homing at."""
        self.trace.append(
            {
                **({"event": event} if event else {}),
                **({"veto": True} if self.vetoed else {}),
                "node": self.node,
                "plan": plan,
                "goal_nodes": self.goal_nodes,
                "goal_p": [round(p, 3) for p in self.goal_p],
                "to_goal": None if self.node is None else _finite(self.to_goal[self.node]),
                "view_to_goal": _finite(self.view_cost),
            }
        )
        self.vetoed = False  # a veto marks its own view's entry only (homing views log too)


def still_after(still: int, action: int, blocked: bool) -> int:
    """Views in a row without a forward move that went through (nav.arrive_stuck), after
    ``action``: a turn, a no-op or a blocked forward move adds one, a forward move resets."""
    return 0 if action == FORWARD and not blocked else still + 1


def mean_probs(logits: np.ndarray) -> np.ndarray:
    """(N, 4) controller logits toward N targets -> (4,) the mean of their softmaxes, the
    no-op set to -1 (it never brings a target closer)."""
    probs = np.exp(logits - logits.max(1, keepdims=True))
    probs = (probs / probs.sum(1, keepdims=True)).mean(0)
    probs[NOOP] = -1.0
    return probs


def _finite(x: float) -> float | None:
    """A cost for trials.json: None for no path (json has no infinity)."""
    return float(x) if np.isfinite(x) else None
