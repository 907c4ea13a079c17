"""Homing on the metric map where the stop fires (the `nav` agent's ``map_home_*``; round 8).

The stack's main failure on dev was a stop 0.5-0.8 m beside the goal: the head's P(same place)
cannot tell a view there from one at the goal, and seven rounds of stop rules on it did not
move the failures (docs/nav-study.md). The exploration's metric map (posegraph.py: the recorded
actions placed by the graph's loop closures; no pose read) says where the goal's nodes are and
where the node the view matches is, to about 0.1 m. So when the stop fires, the agent takes
its view's best node's map pose as its own, and when the map puts the goal's nodes (their
median position; the best one's heading) between ``map_home_min`` and ``map_home_max`` metres
away, it drives there by dead reckoning before stopping: turn toward the goal place, step
forward until within ``map_home_tol``, turn to the goal heading. Closer than the minimum it is
probably inside already; farther than the maximum the stop was at a look-alike, or the map or
the match is wrong, and moving would not help.

``plan_home(..., arriving=True)`` (``arrive_m`` > 0; round 9) homes the same way where the stop
has not fired but the map already puts the view's best node within ``arrive_m`` of the goal's
place: the trials that passed through the region without stopping.

``arrive_confirm`` > 0 (round 10) asks arrival for a second opinion from the agent's own dead
reckoning (``dead_reckon``): an earlier confident match, carried forward by the moves since
(``carry``), has to land near the view's best node on the map; with ``arrive_fuse`` (round 11)
the homing starts from ``mean_pose`` of that node and the confirming fixes, not from the node.

``homing_moves`` plans the moves from the estimate (each move does what it should: the room is
kinematic); the agent runs them and stops early where a forward move is blocked.
"""

from __future__ import annotations

import math

import numpy as np

from vaimitate.config import NavConfig
from vaimitate.learn.odometry import FORWARD, LEFT, RIGHT
from vaimitate.sim.robot import wrap

OptPose = np.ndarray | None
"""a (3,) map pose, or None: the view's best node's"""
Moves = list[int] | None
"""homing's moves, or None: no homing"""

MOST_MOVES = 40
"""moves a homing may take (its turns included)"""


PLACE_RULES = ("median", "centre")
"""nav.goal_place: how the goal nodes' positions give the goal's place (``goal_place``)"""


def goal_place(
    pose: np.ndarray,
    part: np.ndarray,
    goal_nodes: list[int],
    near_m: float = 0.0,
    rule: str = "median",
) -> np.ndarray:
    """pose: (F, 3) the map, part: (F,) its connected sets -> (3,) the goal's map pose from the
    goal nodes on the best one's set (``near_m`` > 0: those within ``near_m`` of the best one on
    the map, itself always): their median position (``rule`` median) or the centre of the box
    around them (centre: the point whose farthest node, along each axis, is nearest; between
    two look-alike places under a metre apart it lies within half a metre of both), and the
    best one's heading."""
    nodes = np.asarray(goal_nodes)
    same = nodes[part[nodes] == part[nodes[0]]]
    xy = pose[same, :2]
    if near_m > 0:
        xy = xy[np.hypot(*(xy - xy[0]).T) <= near_m]
    where = (xy.min(0) + xy.max(0)) / 2 if rule == "centre" else np.median(xy, axis=0)
    return np.r_[where, pose[nodes[0], 2]]


def goal_place_for(
    pose: np.ndarray, part: np.ndarray, goal_nodes: list[int], cfg: NavConfig
) -> np.ndarray:
    """``goal_place`` under the agent's ``nav.goal_place_m`` and ``nav.goal_place``: the one
    call the drive, homing, arrival and the veto share, so that they agree on the place."""
    return goal_place(pose, part, goal_nodes, cfg.goal_place_m, cfg.goal_place)


def homing_moves(
    est: np.ndarray,
    goal: np.ndarray,
    step_m: float,
    turn_deg: float,
    tol: float,
    align: bool = True,
) -> list[int]:
    """est, goal: (3,) [x, y, yaw] map poses -> the moves from ``est`` to within ``tol`` of the
    goal's position, at most ``MOST_MOVES``, then (``align``) to its heading within half a
    turn (those turns uncapped). Without the last turns the robot ends facing the way it
    drove, and on dev that spoiled more stops than homing saved (scripts/probes/map_home.py).
    The approach ends where no step gets nearer (within half a step, or the step the heading
    allows would not): with a ``tol`` under half a step the robot would overshoot and turn
    back (round 12). A ``tol`` over 0.51 steps (0.2 m, round 9's, with steps of 0.1 m) ends the
    loop before either test can fire. The default since round 22 is 0.05 m."""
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
    # the turns to the goal's heading are never cut by the cap: ending the wrong way fails
    while align and abs(wrap(goal[2] - yaw)) > turn / 2:
        left = wrap(goal[2] - yaw) > 0
        moves.append(LEFT if left else RIGHT)
        yaw += turn if left else -turn
    return moves


def turns_only(moves: list[int]) -> list[int]:
    """The homing moves left -> only their net turn, as turns: after a blocked forward move the
    robot gives up the approach but still ends facing the heading the plan would have."""
    net = sum(1 if m == LEFT else -1 if m == RIGHT else 0 for m in moves)
    return [LEFT] * net if net > 0 else [RIGHT] * -net


def dead_reckon(odo: np.ndarray, action: int, blocked: bool, step_m: float, turn_deg: float):
    """odo: (3,) [x, y, yaw] the agent's pose in its own frame -> (3,) after ``action`` at its
    nominal size (a blocked move, by the bumper, moved nothing, a turn included: against
    furniture the robot's footprint can block a turn; a no-op moves nothing either)."""
    x, y, yaw = (float(v) for v in odo)
    if blocked:
        return np.array([x, y, yaw])
    if action == FORWARD:
        x, y = x + step_m * math.cos(yaw), y + step_m * math.sin(yaw)
    elif action in (LEFT, RIGHT):
        yaw += math.radians(turn_deg) * (1 if action == LEFT else -1)
    return np.array([x, y, yaw])


def carry(fix: np.ndarray, odo_then: np.ndarray, odo_now: np.ndarray) -> np.ndarray:
    """fix: (3,) the map pose matched at an earlier view; odo_then, odo_now: (3,) the agent's
    dead reckoning then and now -> (3,) the map pose the moves since lead to from ``fix``."""
    dx, dy = odo_now[0] - odo_then[0], odo_now[1] - odo_then[1]
    c, s = math.cos(odo_then[2]), math.sin(odo_then[2])
    ahead, left = c * dx + s * dy, -s * dx + c * dy  # the move in the frame of the view then
    c, s = math.cos(fix[2]), math.sin(fix[2])
    turn = odo_now[2] - odo_then[2]
    return np.array([fix[0] + c * ahead - s * left, fix[1] + s * ahead + c * left, fix[2] + turn])


def mean_pose(poses: list[np.ndarray]) -> np.ndarray:
    """(3,) [x, y, yaw] map poses -> (3,) their mean position and circular mean heading."""
    a = np.asarray(poses, np.float64)
    return np.r_[a[:, :2].mean(0), math.atan2(np.sin(a[:, 2]).mean(), np.cos(a[:, 2]).mean())]


def plan_home(
    pose: np.ndarray,
    part: np.ndarray,
    node: int,
    goal_nodes: list[int],
    cfg: NavConfig,
    step_m: float,
    turn_deg: float,
    arriving: bool = False,
    start: OptPose = None,
    at: OptPose = None,
) -> Moves:
    """pose: (F, 3) the map, part: (F,) its connected sets, node: the view's best node -> the
    moves home (``homing_moves``; [] when there already: STOP), or None: no homing here.

    Where the stop fired (``arriving`` False): None when the goal is on another part of the map
    or not between ``map_home_min`` and ``map_home_max`` away (the agent stops at once); nearer
    than ``map_home_min``, with ``map_home_turn``, only the turns to the goal's heading (round 9:
    the region asks 45°, and stops 0.4 m from the goal failed by a few degrees).
    Before it (``arriving``): None (drive on) unless ``arrive_m`` > 0 and the map puts the
    goal's place within ``arrive_m`` on the node's part; there the goal's place is that of its
    best ``arrive_goal_k`` nodes (0: all) and the homing stops within ``arrive_tol`` (round 12).
    ``start``: (3,) where the homing starts on the map (``arrive_fuse``), the node's pose when
    None; ``at``: (3,) the pose the distance tests above use, the node's when None
    (``drive_home``: both are the drive's map pose)."""
    if (arriving and cfg.arrive_m <= 0) or part[node] != part[goal_nodes[0]]:
        return None
    k = cfg.arrive_goal_k if arriving else 0
    goal = goal_place_for(pose, part, goal_nodes[:k] if k > 0 else goal_nodes, cfg)
    at = pose[node] if at is None else at
    dist = float(np.hypot(*(goal[:2] - at[:2])))
    start = pose[node] if start is None else start
    if arriving:
        near = dist <= cfg.arrive_m
        return homing_moves(start, goal, step_m, turn_deg, cfg.arrive_tol) if near else None
    if cfg.map_home_turn and dist <= cfg.map_home_min:  # inside already: face the goal's way
        return homing_moves(at, goal, step_m, turn_deg, math.inf)
    near = cfg.map_home_min < dist < cfg.map_home_max
    return homing_moves(start, goal, step_m, turn_deg, cfg.map_home_tol) if near else None
