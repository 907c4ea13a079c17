"""The simulated world: action geometry, collisions, determinism, the camera."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pybullet as p
import pytest

from vaimitate.config import CollectConfig, EnvConfig
from vaimitate.sim.camera import to_model_view
from vaimitate.sim.explore import ActionSampler, explore
from vaimitate.sim.planner import BOUNDS, Region, shortest_path
from vaimitate.sim.robot import RADIUS
from vaimitate.sim.room import RoomError, load_layout
from vaimitate.sim.world import World


def test_forward_moves_ten_centimetres_along_heading(world: World) -> None:
    world.robot.set_pose(0.0, -0.5, math.radians(30))
    assert world.step(0) is False
    x, y, yaw = world.pose
    assert math.hypot(x, y + 0.5) == pytest.approx(0.10, abs=1e-6)
    assert math.atan2(y + 0.5, x) == pytest.approx(math.radians(30), abs=1e-6)
    assert yaw == pytest.approx(math.radians(30), abs=1e-6)


@pytest.mark.parametrize("action, sign", [(1, -1), (2, +1)])
def test_turns_are_fifteen_degrees(world: World, action: int, sign: int) -> None:
    world.robot.set_pose(0.0, -0.5, 0.0)
    world.step(action)
    x, y, yaw = world.pose
    assert (x, y) == pytest.approx((0.0, -0.5))
    assert yaw == pytest.approx(sign * math.radians(15), abs=1e-6)


def test_noop_keeps_pose(world: World) -> None:
    world.robot.set_pose(0.3, -0.5, 1.0)
    before = world.pose
    assert world.step(3) is False
    assert world.pose == pytest.approx(before)


def test_wall_blocks_the_robot_and_the_move_is_undone(world: World) -> None:
    hx, _ = world.room.half
    # facing the east wall, 5 cm short of touching it
    assert world.is_free(hx - RADIUS - 0.05, -2.0)
    world.robot.set_pose(hx - RADIUS - 0.05, -2.0, 0.0)
    before = world.pose
    assert world.step(0) is True
    assert world.pose == pytest.approx(before)
    # turning in place never collides for a round base
    assert world.step(2) is False


def test_robot_is_hidden_from_its_camera(world: World) -> None:
    alphas = [v[7][3] for v in p.getVisualShapeData(world.robot.id, physicsClientId=world.client)]
    assert alphas and all(a == 0 for a in alphas)


def test_frames_are_real_renders(world: World) -> None:
    world.robot.set_pose(0.0, -0.5, 0.0)
    rgb = world.render()
    assert rgb.shape == (84, 84, 3) and rgb.dtype == np.uint8
    assert rgb.std() > 10  # a furnished room, not a blank image
    grey = to_model_view(rgb[None])
    assert grey.shape == (1, 42, 42) and grey.dtype == np.uint8
    world.step(2)
    assert np.abs(world.render().astype(int) - rgb).mean() > 1  # turning changes the view


def test_same_seed_gives_identical_frames_and_poses(world: World) -> None:
    cfg = CollectConfig()
    a = explore(world, 60, np.random.default_rng(5), cfg)
    with World(EnvConfig()) as other:
        b = explore(other, 60, np.random.default_rng(5), cfg)
    for name in a._fields:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    c = explore(world, 60, np.random.default_rng(6), cfg)
    assert not np.array_equal(a.pose, c.pose)


def test_exploration_segments_end_at_bumps(world: World) -> None:
    traj = explore(world, 400, np.random.default_rng(0), CollectConfig())
    assert (traj.action >= 0).sum() == 400
    ends = np.flatnonzero(traj.action < 0)
    assert ends[-1] == len(traj.action) - 1
    assert np.array_equal(np.flatnonzero(np.diff(traj.segment)), ends[:-1])
    assert traj.collided[ends[:-1]].all()  # every segment but the last ended with a bump
    # inside a segment the poses follow the actions: one step is at most 10 cm
    inside = np.flatnonzero(traj.action[:-1] >= 0)
    step = np.hypot(*(traj.pose[inside + 1, :2] - traj.pose[inside, :2]).T)
    assert step.max() <= 0.1 + 1e-5


def test_action_sampler_repeats_and_noop_rate() -> None:
    sample = ActionSampler(CollectConfig(), np.random.default_rng(0))
    draws: list[tuple[int, int]] = []  # (action, repeats) of each fresh draw
    for _ in range(20_000):
        fresh = sample.left == 0
        a = sample()
        if fresh:
            draws.append((a, sample.left + 1))
    d = np.array(draws)
    move, noop = d[d[:, 0] < 3, 1], d[d[:, 0] == 3, 1]
    assert move.min() == 1 and move.max() == 5
    assert noop.min() == 1 and noop.max() == 2
    assert 0.03 < (d[:, 0] == 3).mean() < 0.07  # no-op drawn with p = 0.05
    assert set(d[:, 0]) == {0, 1, 2, 3}


def test_unknown_room_is_a_clear_error() -> None:
    with pytest.raises(RoomError, match="not found"):
        load_layout("no-such-room")


@pytest.mark.slow
def test_dynamic_mode_drives_the_wheels() -> None:
    with World(EnvConfig(motion="dynamic")) as w:
        w.robot.set_pose(0.0, -0.5, 0.0)
        assert w.step(0) is False
        x, y, yaw = w.pose
        assert x == pytest.approx(0.10, abs=0.03) and abs(y + 0.5) < 0.02
        w.step(2)
        assert w.pose[2] - yaw == pytest.approx(math.radians(15), abs=math.radians(5))


def test_dynamic_mode_blocks_what_kinematic_blocks() -> None:
    """The wheeled body hits what the kinematic one does: a point within pybullet's contact
    margin is not a hit. Counting those once left the robot stuck beside a box, where every
    move and both turns were "blocked" (the pose below, from an evaluation)."""
    beside_a_box = (-2.388, -0.027, 3.038)
    rng = np.random.default_rng(1)
    with World(EnvConfig()) as kin, World(EnvConfig(motion="dynamic")) as dyn:
        for a in (1, 2):
            dyn.robot.set_pose(*beside_a_box)
            assert dyn.step(a) is False
        agree = total = 0
        for _ in range(60):
            pose = kin.random_free_pose(rng)
            for a in range(3):
                kin.robot.set_pose(*pose)
                dyn.robot.set_pose(*pose)
                agree += kin.step(a) == dyn.step(a)
                total += 1
        assert agree >= total - 2, (agree, total)


def test_pybullet_banner_is_silenced_on_import_and_connect() -> None:
    # pybullet prints its build time to C stderr; users should see our output only.
    code = (
        "from vaimitate.config import EnvConfig\n"
        "from vaimitate.sim.world import World\n"
        "World(EnvConfig()).close()\n"
        "print('done')\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout == "done\n"
    assert "build time" not in run.stderr


def test_every_astar_bound_finds_the_breadth_first_length(world: World) -> None:
    """The planner's bounds are admissible: on start/goal pairs in the real room (furniture
    and walls in the way for some), each finds the length a breadth-first search finds."""
    rng = np.random.default_rng(3)
    lengths = {name: [] for name in BOUNDS}
    while len(lengths["none"]) < 10:
        x, y, yaw = world.random_free_pose(rng)
        r, b = rng.uniform(0.6, 1.0), yaw + rng.uniform(-1.5, 1.5)  # ahead, to either side
        gx, gy = x + r * math.cos(b), y + r * math.sin(b)
        if not world.is_free(gx, gy):
            continue
        goal = Region(gx, gy, b + rng.uniform(-1.5, 1.5), 0.5, 45.0)
        for name in BOUNDS:
            path = shortest_path(world, (x, y, yaw), goal, max_steps=11, bound=name)
            lengths[name].append(None if path is None else len(path))
    assert lengths["bearing"] == lengths["none"] == lengths["max"]
    found = [n for n in lengths["none"] if n is not None]
    assert len(found) >= 6 and max(found) >= 8  # not only the trivial pairs
