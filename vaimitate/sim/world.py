"""The world: one pybullet client holding the room, the robot and its camera."""

from __future__ import annotations

import json
import math
from importlib.metadata import version

import numpy as np
import pybullet as p

from vaimitate.config import ACTION_NAMES, EnvConfig, from_dict, to_dict
from vaimitate.sim import quiet_c_output
from vaimitate.sim.camera import Camera
from vaimitate.sim.robot import RADIUS, Robot
from vaimitate.sim.room import Room, build_room, load_layout
from vaimitate.sim.textures import RENDER_VERSION
from vaimitate.truth import guard


class World:
    """A TurtleBot in a furnished room, stepped with the paper's four discrete actions.

    Actions (paper order): 0 forward, 1 turn_right, 2 turn_left, 3 noop.
    """

    def __init__(self, env: EnvConfig, layout: dict | None = None):
        self.env = env
        with quiet_c_output():  # pybullet prints its banner again on connect
            self.client = p.connect(p.DIRECT)
        try:
            self._room = build_room(self.client, env.room, layout)
            p.setGravity(0, 0, -9.81, physicsClientId=self.client)  # used in dynamic mode only
            self.robot = Robot(self.client, self._room.floor_id, env.motion)
            self.camera = Camera(self.client, env.camera)
        except Exception:
            p.disconnect(self.client)
            raise
        # the planner's collision memo (sim/planner.py), 1 cm cells: the furniture has no mass
        # (it never moves) and the robot's base is round (the heading does not matter)
        self.free_cells: dict[tuple[int, int], bool] = {}
        turn = math.radians(env.turn_step_deg)
        # (forward metres, turn radians, left positive) of each action
        self.moves = [(env.forward_step_m, 0.0), (0.0, -turn), (0.0, turn), (0.0, 0.0)]

    def close(self) -> None:
        if p.isConnected(self.client):
            p.disconnect(self.client)

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def pose(self) -> tuple[float, float, float]:
        """The robot's (x, y, yaw): ground truth, refused while an agent acts."""
        return self.robot.pose

    @property
    def room(self) -> Room:
        """The room and its layout: ground truth, refused while an agent acts."""
        guard("the room's layout")
        return self._room

    def step(self, action: int) -> bool:
        """Apply one of the four actions; True if it was blocked (the robot did not move)."""
        fwd, turn = self.moves[action]
        if fwd == 0.0 and turn == 0.0:
            return False
        return self.robot.move(fwd, turn)

    def render(self) -> np.ndarray:
        """The first-person RGB frame (H, W, 3) uint8 from the current pose."""
        return self.camera.render(*self.robot._pose)

    def is_free(self, x: float, y: float, yaw: float = 0.0) -> bool:
        """Whether the robot fits at (x, y) (the robot is left where it was)."""
        hx, hy = self._room.half
        if abs(x) > hx - RADIUS or abs(y) > hy - RADIUS:
            return False
        old = self.robot._pose
        self.robot.set_pose(x, y, yaw)
        free = not self.robot.in_collision()
        self.robot.set_pose(*old)
        return free

    def random_free_pose(
        self, rng: np.random.Generator, tries: int = 1000
    ) -> tuple[float, float, float]:
        """A uniformly drawn collision-free pose."""
        hx, hy = self._room.half
        for _ in range(tries):
            x = rng.uniform(-hx + RADIUS, hx - RADIUS)
            y = rng.uniform(-hy + RADIUS, hy - RADIUS)
            yaw = rng.uniform(-math.pi, math.pi)
            if self.is_free(x, y, yaw):
                return float(x), float(y), float(yaw)
        raise RuntimeError("no free pose found in the room: is it full of furniture?")


def describe_env(env: EnvConfig) -> dict:
    """The full environment description stored with every dataset and checkpoint.

    Frames are identical only for the same layout, camera, step sizes and pybullet build, so
    all of them are part of it.
    """
    return {
        "config": to_dict(env),
        "layout": load_layout(env.room),
        "action_names": list(ACTION_NAMES),
        "pybullet_version": version("pybullet"),
        "pybullet_api_version": p.getAPIVersion(),
        "render_version": RENDER_VERSION,
    }


def world_from_description(desc: dict) -> World:
    """Rebuild the exact world a dataset or checkpoint was made in (its stored layout)."""
    return World(from_dict(EnvConfig, desc["config"]), layout=desc["layout"])


def env_json(env: EnvConfig) -> str:
    """Canonical JSON of the environment: equal strings mean identical worlds."""
    return json.dumps(describe_env(env), sort_keys=True)
