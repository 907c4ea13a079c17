"""The map drive (navigate/map_drive.py): free cells, the lattice's moves and values, the
fixes' vote. Hand-made maps with exact kinematics; the agent in a real room is in test_nav.py
(every execution mode runs a trial)."""

from __future__ import annotations

import math

import numpy as np

from vaimitate.navigate.macros import FORWARD, LEFT, RIGHT
from vaimitate.navigate.map_drive import FreeSpace, Lattice, MapFixes
from vaimitate.navigate.map_home import dead_reckon

STEP, TURN = 0.1, 15.0


def _corridor() -> np.ndarray:
    """(N, 2) positions along an L: east 2 m along y = 0, then north 2 m along x = 2."""
    t = np.linspace(0, 2, 81)
    return np.r_[np.c_[t, 0 * t], np.c_[2 + 0 * t, t]]


def _drive(lat: Lattice, values: np.ndarray, pose: np.ndarray, most: int = 200) -> list[int]:
    """The lattice's actions from ``pose`` with exact moves until it has none (at the goal)."""
    actions = []
    for _ in range(most):
        a = lat.action(values, pose)
        if a is None:
            break
        assert lat.space.inside(lat.space.index(pose[:2])), pose  # never off the free cells
        actions.append(a)
        pose = dead_reckon(pose, a, False, STEP, TURN)
    return actions


def test_free_cells_are_those_near_a_visited_position() -> None:
    space = FreeSpace(_corridor(), radius=0.1)
    assert space.inside(space.index(np.array([1.0, 0.05])))
    assert space.inside(space.index(np.array([2.05, 1.5])))
    assert not space.inside(space.index(np.array([1.0, 0.25])))  # beside the corridor
    assert not space.inside(space.index(np.array([1.0, 1.0])))  # the L's inside corner
    assert not space.inside(space.index(np.array([9.0, 9.0])))  # off the grid


def test_the_drive_goes_round_the_corner_in_about_the_fewest_actions() -> None:
    lat = Lattice(FreeSpace(_corridor(), radius=0.1), STEP, TURN)
    goal = np.array([2.0, 1.8, math.pi / 2])  # the L's far end, facing north
    values = lat.values(goal, 0.1, 30.0)
    start = np.array([0.1, 0.0, math.pi])  # the near end, facing away (west)
    actions = _drive(lat, values, start)
    pose = start
    for a in actions:
        pose = dead_reckon(pose, a, False, STEP, TURN)
    assert math.hypot(pose[0] - 2.0, pose[1] - 1.8) <= 0.15
    assert abs(math.degrees(math.remainder(pose[2] - goal[2], 2 * math.pi))) <= 30 + 1e-6
    # the fewest: 12 turns to face east, 19 steps, 6 turns north, 18 steps (give or take the
    # lattice's cells); a straight line through the inside corner is not free
    assert 50 <= len(actions) <= 60, len(actions)
    assert actions.count(LEFT) + actions.count(RIGHT) <= 20
    # it turns the shorter way: from west to east is 12 either way, then north is left
    assert actions[actions.index(FORWARD) :].count(RIGHT) <= 1


def test_the_drive_turns_the_short_way_to_the_goals_heading() -> None:
    lat = Lattice(FreeSpace(_corridor(), radius=0.1), STEP, TURN)
    goal = np.array([1.0, 0.0, 0.0])
    values = lat.values(goal, 0.1, 0.0)  # the heading exactly
    actions = _drive(lat, values, np.array([1.0, 0.0, math.radians(60)]))
    assert actions == [RIGHT] * 4  # 60 degrees right, not 300 left
    # positive control: facing the other way round, it turns left
    assert _drive(lat, values, np.array([1.0, 0.0, math.radians(-45)])) == [LEFT] * 3


def test_a_blocked_forward_is_not_tried_again_from_that_pose() -> None:
    lat = Lattice(FreeSpace(_corridor(), radius=0.1), STEP, TURN)
    goal = np.array([1.5, 0.0, 0.0])
    pose = np.array([1.0, 0.0, 0.0])
    assert lat.action(lat.values(goal, 0.1, 30.0), pose) == FORWARD
    lat.block(pose)
    assert lat.action(lat.values(goal, 0.1, 30.0), pose) in (LEFT, RIGHT)
    assert not lat.space.inside(lat.space.index(np.array([1.1, 0.0])))


def test_a_clearance_margin_keeps_the_drive_off_the_edge() -> None:
    # a 0.6 m wide room, 2 m long: the drive along it keeps to the middle with the margin
    x, y = np.meshgrid(np.linspace(0, 2, 41), np.linspace(-0.3, 0.3, 13))
    space_xy = np.c_[x.ravel(), y.ravel()]
    goal = np.array([1.9, 0.25, 0.0])
    for clear in (0.0, 0.2):
        lat = Lattice(FreeSpace(space_xy, radius=0.05), STEP, TURN, clear_m=clear)
        values = lat.values(goal, 0.1, 90.0)
        pose = np.array([0.1, 0.25, 0.0])
        ys = []
        for a in _drive(lat, values, pose):
            pose = dead_reckon(pose, a, False, STEP, TURN)
            ys.append(pose[1])
        # without the margin it hugs the edge it started at; with it, it leaves it
        assert (min(ys) > 0.2) == (clear == 0.0), (clear, min(ys))


def test_the_fixes_vote_out_a_look_alike_and_follow_the_moves() -> None:
    fixes = MapFixes(window=10)
    odo = np.zeros(3)
    for view in range(6):
        pose = np.array([1.0, 2.0, math.pi / 2]) + (view == 3) * np.array([1.5, 0.0, 1.0])
        fixes.add(view, odo, pose)  # view 3: a look-alike 1.5 m away
    est = fixes.estimate(5, odo)
    assert np.allclose(est, [1.0, 2.0, math.pi / 2], atol=1e-9)
    odo = dead_reckon(dead_reckon(odo, FORWARD, False, STEP, TURN), RIGHT, False, STEP, TURN)
    est = fixes.estimate(6, odo)  # one step north, then a right turn, on the map
    assert np.allclose(est, [1.0, 2.1, math.pi / 2 - math.radians(TURN)], atol=1e-9)
    assert fixes.estimate(16, odo) is None  # every fix older than the window


def test_the_drive_reaches_a_goal_round_the_furniture_of_a_real_room(world) -> None:
    """The lattice on the free positions of the real room (a 0.1 m grid of poses where the
    robot fits, as an exploration would visit), driven with the robot's own pose: it ends
    inside the goal region with few bumps, in at most 1.5 times the planner's fewest actions
    (sim/planner.py, the room's collisions: the control on the length). The graph's plan, for
    comparison, took 2.1 times the fewest on the tuning files (docs/nav-study.md, round 18)."""
    from vaimitate.sim.planner import Region, shortest_path

    hx, hy = world.room.half
    grid = np.mgrid[-hx:hx:0.1, -hy:hy:0.1].reshape(2, -1).T
    free = np.array([p for p in grid if world.is_free(p[0], p[1], 0.0)])
    lat = Lattice(FreeSpace(free, radius=0.1), STEP, TURN, clear_m=0.15)  # the defaults
    start, goal = (2.37, -0.66, math.radians(47.5)), (2.61, -2.49, math.radians(-104.7))
    values = lat.values(np.array(goal), 0.1, 30.0)
    world.robot.set_pose(*start)
    steps, bumps = 0, 0
    while steps < 120:
        a = lat.action(values, np.array(world.pose))
        if a is None:
            break
        if world.step(a):
            bumps += 1
            lat.block(np.array(world.pose))
            values = lat.values(np.array(goal), 0.1, 30.0)
        steps += 1
    x, y, yaw = world.pose
    assert math.hypot(x - goal[0], y - goal[1]) <= 0.5, world.pose
    assert abs(math.degrees(math.remainder(yaw - goal[2], 2 * math.pi))) <= 45
    # the planner into the drive's own goal (0.1 m, 30 degrees): 34 actions; the drive took 48
    # with 2 bumps when this test was written (its free cells were checked at one heading)
    fewest = shortest_path(world, start, Region(*goal, 0.1, 30.0))
    assert fewest is not None and steps <= 1.5 * len(fewest) and bumps <= 3, (
        steps,
        len(fewest),
        bumps,
    )
