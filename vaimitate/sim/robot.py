"""The TurtleBot 2 body: loading, the four actions, and collisions by contact points."""

from __future__ import annotations

import math
from pathlib import Path

import pybullet as p

from vaimitate.truth import guard

URDF = Path(__file__).resolve().parents[1] / "assets" / "turtlebot2.urdf"
WHEEL_RADIUS = 0.035
WHEEL_SEPARATION = 0.23
RADIUS = 0.177
PHYSICS_HZ = 240
WHEEL_SPEED = 6.0
"""rad/s of the wheels in dynamic mode (0.21 m/s, near the Kobuki's 0.2 m/s cruise)"""
MOTIONS = ("kinematic", "dynamic")


def wrap(angle: float) -> float:
    """An angle in radians wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


class Robot:
    """A TurtleBot in a room; its pose is (x, y, yaw) on the floor.

    Kinematic motion sets the pose exactly (deterministic, 0.04 ms a move); dynamic motion drives
    the wheels with velocity control at 240 Hz (realistic, 9.9 ms a move: 1.8x a kinematic
    step once the camera's render is counted; bench/bench_motion.py). Either way a move that ends
    in contact with anything but the floor is undone and reported as a collision.
    """

    def __init__(self, client: int, floor_id: int, motion: str = "kinematic"):
        if motion not in MOTIONS:
            raise ValueError(f"unknown motion '{motion}' (valid: {', '.join(MOTIONS)})")
        self.client, self.floor_id, self.motion = client, floor_id, motion
        self.id = p.loadURDF(str(URDF), [0, 0, 0], useFixedBase=False, physicsClientId=client)
        # hide every link from the camera: the robot's own meshes would cover the view and cost time
        for link in range(-1, p.getNumJoints(self.id, physicsClientId=client)):
            p.changeVisualShape(self.id, link, rgbaColor=[0, 0, 0, 0], physicsClientId=client)
        if motion == "dynamic":
            # the casters (spheres on the base link) must slide, the wheels must grip
            p.changeDynamics(self.id, -1, lateralFriction=0.0, physicsClientId=client)
            for joint in (0, 1):
                p.changeDynamics(self.id, joint, lateralFriction=1.0, physicsClientId=client)
        self._pose = (0.0, 0.0, 0.0)

    # --- pose and contacts -------------------------------------------------------------------
    @property
    def pose(self) -> tuple[float, float, float]:
        """(x, y, yaw): ground truth, refused while an agent acts (vaimitate/truth.py)."""
        guard("the robot's pose")
        return self._pose

    def set_pose(self, x: float, y: float, yaw: float) -> None:
        """Place the robot exactly (no collision check)."""
        quat = p.getQuaternionFromEuler([0, 0, yaw])
        p.resetBasePositionAndOrientation(self.id, [x, y, 0.0], quat, physicsClientId=self.client)
        p.resetBaseVelocity(self.id, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        self._pose = (float(x), float(y), float(wrap(yaw)))

    def _contacts(self, detect: bool = True) -> list[tuple]:
        """pybullet's contact points with anything but the floor ([2] the other body, [8] the
        distance, <= 0 touching), from a fresh detection or (``detect`` False) the last step."""
        if detect:
            p.performCollisionDetection(physicsClientId=self.client)
        contacts = p.getContactPoints(bodyA=self.id, physicsClientId=self.client)
        return [cp for cp in contacts if cp[2] != self.floor_id]

    def in_collision(self) -> bool:
        """True when any link touches anything but the floor (penetration, not proximity)."""
        return any(cp[8] <= 0.0 for cp in self._contacts())

    def try_pose(self, x: float, y: float, yaw: float) -> bool:
        """Move to a pose if it is free; otherwise stay. Returns True when blocked."""
        old = self._pose
        self.set_pose(x, y, yaw)
        if self.in_collision():
            self.set_pose(*old)
            return True
        return False

    # --- motion ------------------------------------------------------------------------------
    def move(self, forward_m: float, turn_rad: float) -> bool:
        """Drive ``forward_m`` along the heading, then turn by ``turn_rad`` (left positive).

        Returns True if the move was blocked (the robot is left where it was).
        """
        if self.motion == "kinematic":
            x, y, yaw = self._pose
            return self.try_pose(
                x + forward_m * math.cos(yaw), y + forward_m * math.sin(yaw), yaw + turn_rad
            )
        return self._drive(forward_m, turn_rad)

    def _drive(self, forward_m: float, turn_rad: float) -> bool:
        """Dynamic mode: wheel velocity control until the nominal distance or angle is covered."""
        start = self._pose
        # a hit is a touch (distance <= 0, as in_collision), not a point within pybullet's
        # contact margin (up to ~1 cm apart), and not a body already that near at the start:
        # counting those left the robot stuck beside a box, every move and turn "blocked"
        # though none would touch; a move that ends in contact with one is undone below
        touching = {cp[2] for cp in self._contacts()}
        v_lin = WHEEL_SPEED * WHEEL_RADIUS
        if forward_m != 0.0:
            sign = 1.0 if forward_m > 0 else -1.0
            wl = wr = sign * WHEEL_SPEED
            steps = round(abs(forward_m) / v_lin * PHYSICS_HZ)
        else:
            sign = 1.0 if turn_rad > 0 else -1.0
            wl, wr = -sign * WHEEL_SPEED, sign * WHEEL_SPEED
            omega = 2 * v_lin / WHEEL_SEPARATION
            steps = round(abs(turn_rad) / omega * PHYSICS_HZ)
        for i in range(steps + PHYSICS_HZ // 20):  # then 50 ms braking to settle
            on = i < steps
            for joint, w in ((0, wl), (1, wr)):
                p.setJointMotorControl2(
                    self.id,
                    joint,
                    p.VELOCITY_CONTROL,
                    targetVelocity=w if on else 0.0,
                    force=5.0,
                    physicsClientId=self.client,
                )
            p.stepSimulation(physicsClientId=self.client)
            if any(cp[8] <= 0.0 and cp[2] not in touching for cp in self._contacts(False)):
                self.set_pose(*start)
                return True
        pos, quat = p.getBasePositionAndOrientation(self.id, physicsClientId=self.client)
        yaw = p.getEulerFromQuaternion(quat)[2]
        # keep the base upright and on the floor: casters are frictionless spheres, so it can tip
        self.set_pose(pos[0], pos[1], yaw)
        if self.in_collision():  # pressed into what it touched at the start, as kinematic
            self.set_pose(*start)
            return True
        return False
