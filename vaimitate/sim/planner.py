"""Shortest paths in the action lattice: A* over (x, y, heading) with the robot's collisions.

The lattice is what the agent can actually do: headings in multiples of the turn step, moves of
one forward step, a forward move that would collide is not an edge. A path ends as soon as the
robot is inside the goal region (within ``tol_m`` and ``tol_deg`` of the goal pose), which is the
success rule of a trial, so the path length is the fewest steps a perfect agent needs.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

from vaimitate.sim.robot import wrap
from vaimitate.sim.world import World

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class Region:
    """The goal region: a pose and tolerances."""

    x: float
    y: float
    yaw: float
    tol_m: float
    tol_deg: float

    def contains(self, x: float, y: float, yaw: float) -> bool:
        return (
            math.hypot(x - self.x, y - self.y) <= self.tol_m
            and abs(math.degrees(wrap(yaw - self.yaw))) <= self.tol_deg
        )


EPS = 1e-9

BOUNDS = {
    # forward moves and turns are separate actions, so their bounds add
    "bearing": lambda d, a, c: d + max(a, c),
    "max": lambda d, a, c: max(d, a),  # until round 17: 6x the states popped, 4-5x the time
    "none": lambda d, a, c: 0.0,  # uniform cost: breadth first
}
"""A* lower bounds on the actions left, from the forward steps to the goal's disc ``d``, the
turns to its heading ``a`` and the turns to face into the disc ``c``. All are admissible, so
all give the same shortest lengths: ``bearing`` is the default, ``max`` the bound before it,
``none`` a breadth-first search (tests/test_sim.py, bench/bench_planner.py). ``c`` holds
because the sum of the forward steps' vectors must point into the disc, and that sum lies in
the span of the headings visited; the final heading needs ``a`` turns of that span too."""


def shortest_path(
    world: World,
    start: Pose,
    goal: Region,
    max_steps: int = 80,
    max_nodes: int = 200_000,
    bound: str = "bearing",
) -> list[int] | None:
    """The fewest actions (0 forward, 1 right, 2 left) from ``start`` into ``goal``, or None.

    Positions are merged on a 1 cm grid: two lattice paths that end within a centimetre with the
    same heading are the same state, which keeps the search small without changing its length.
    ``bound`` names the A* heuristic (``BOUNDS``).
    """
    step = world.env.forward_step_m
    turn = math.radians(world.env.turn_step_deg)
    n_head = round(2 * math.pi / turn)
    tol_rad = math.radians(goal.tol_deg)
    lower = BOUNDS[bound]

    def key(x: float, y: float, h: int) -> tuple[int, int, int]:
        return round(x * 100), round(y * 100), h % n_head

    def heuristic(x: float, y: float, h: int) -> float:
        # each count rounded up: moves are whole, so a bound of 2.3 forward steps is 3 (a hair
        # off the integer first, so that float error never lifts an exact 2 to 3)
        yaw = h * turn + start[2]
        dist = math.hypot(x - goal.x, y - goal.y)
        d = math.ceil(max(0.0, dist - goal.tol_m) / step - EPS)
        a = math.ceil(max(0.0, abs(wrap(yaw - goal.yaw)) - tol_rad) / turn - EPS)
        c = 0
        if dist > goal.tol_m:  # the disc seen from here: its bearing against its half-width
            off = abs(wrap(math.atan2(goal.y - y, goal.x - x) - yaw))
            c = math.ceil(max(0.0, off - math.asin(goal.tol_m / dist)) / turn - EPS)
        return lower(d, a, c)

    x0, y0 = start[0], start[1]
    free = world.free_cells  # shared by every search in this room: it does not change
    saved = world.pose
    # a path is a linked list (action, the path before it): a push costs one tuple, not a copy
    frontier = [(heuristic(x0, y0, 0), 0, x0, y0, 0, None)]
    seen = {key(x0, y0, 0): 0}
    expanded = 0
    try:
        while frontier and expanded < max_nodes:
            _, g, x, y, h, path = heapq.heappop(frontier)
            if goal.contains(x, y, start[2] + h * turn):
                return _unwind(path)
            if g >= max_steps:
                continue
            expanded += 1
            yaw = start[2] + h * turn
            for action, (nx, ny, nh) in (
                (0, (x + step * math.cos(yaw), y + step * math.sin(yaw), h)),
                (1, (x, y, h - 1)),
                (2, (x, y, h + 1)),
            ):
                k = key(nx, ny, nh)
                if seen.get(k, math.inf) <= g + 1:
                    continue
                if action == 0:
                    cell = k[:2]
                    if cell not in free:
                        free[cell] = world.is_free(nx, ny, yaw)
                    if not free[cell]:
                        continue
                seen[k] = g + 1
                heapq.heappush(
                    frontier, (g + 1 + heuristic(nx, ny, nh), g + 1, nx, ny, nh, (action, path))
                )
        return None
    finally:
        world.robot.set_pose(*saved)


def _unwind(path: tuple | None) -> list[int]:
    """The linked list (action, before) as the actions in order."""
    actions = []
    while path is not None:
        action, path = path
        actions.append(action)
    return actions[::-1]
