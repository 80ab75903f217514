"""Differential-drive robot tasks: velocity tracking on open ground, navigation in the arena."""

from __future__ import annotations

import collections
from typing import Any

import numpy as np
from dm_control import mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base

from toolbox.models import diffdrive
from toolbox.sim.loading import load_model


class RobotPhysics(mujoco.Physics):
    """Physics of the differential-drive robot, with named accessors."""

    def velocity(self) -> np.ndarray:
        """``[v, omega]``: forward speed of the axle centre (m/s) and yaw rate (rad/s)."""
        return np.array([self.named.data.sensordata["velocity"][0],
                         self.named.data.sensordata["rate"][2]])

    def pose(self) -> np.ndarray:
        """``[x, y, heading]`` of the axle centre."""
        q = self.named.data.qpos
        return np.array([q["x"][0], q["y"][0], q["yaw"][0]])

    def ranges(self, reach: float) -> np.ndarray:
        """The nine rangefinders, right to left; ``reach`` where nothing is in range."""
        raw = np.array([self.named.data.sensordata[n][0] for n in diffdrive.RANGEFINDERS])
        return np.where((raw < 0) | (raw > reach), reach, raw)


class VelocityTracking(base.Task):
    """Track a random constant ``[v, omega]`` reference; reward ``-(e'Qe + tau'R tau)``, Q = R = I
    (the utility of ``docs/plants.md`` section 4, on the tracking error ``e``)."""

    def __init__(self, random: Any = None) -> None:
        self.reference = np.zeros(2)
        super().__init__(random=random)

    def initialize_episode(self, physics: RobotPhysics) -> None:
        """A new reference: v in [-0.5, 1] m/s, omega in [-1, 1] rad/s."""
        self.reference = np.array([self.random.uniform(-0.5, 1.0), self.random.uniform(-1, 1)])
        super().initialize_episode(physics)

    def get_observation(self, physics: RobotPhysics) -> collections.OrderedDict:
        """Velocity and reference."""
        return collections.OrderedDict(velocity=physics.velocity(), reference=self.reference.copy())

    def get_reward(self, physics: RobotPhysics) -> float:
        """Minus the quadratic utility."""
        error = physics.velocity() - self.reference
        return -float(error @ error + physics.data.ctrl @ physics.data.ctrl)


class Navigation(base.Task):
    """Drive from a random start in the south-west to the goal; reward is the progress toward the
    goal per step, -1 for touching an obstacle (a range below 0.05 m), and reaching the goal (within
    0.3 m) ends the episode, as does a collision."""

    def __init__(self, random: Any = None) -> None:
        self._distance = 0.0
        super().__init__(random=random)

    def _goal(self, physics: RobotPhysics) -> np.ndarray:
        return physics.named.model.site_pos["goal"][:2].copy()

    def _to_goal(self, physics: RobotPhysics) -> np.ndarray:
        x, y, heading = physics.pose()
        dx, dy = self._goal(physics) - [x, y]
        c, s = np.cos(heading), np.sin(heading)
        return np.array([c * dx + s * dy, -s * dx + c * dy])

    def initialize_episode(self, physics: RobotPhysics) -> None:
        """Random start in the south-west corner, random heading."""
        q = physics.named.data.qpos
        q["x"], q["y"] = self.random.uniform(-4.2, -3.2, 2)
        q["yaw"] = self.random.uniform(-np.pi, np.pi)
        physics.forward()
        self._distance = float(np.linalg.norm(self._to_goal(physics)))
        super().initialize_episode(physics)

    def get_observation(self, physics: RobotPhysics) -> collections.OrderedDict:
        """Ranges, goal vector in the robot frame, velocity."""
        return collections.OrderedDict(ranges=physics.ranges(diffdrive.DEFAULT.sensor_range),
                                       goal=self._to_goal(physics), velocity=physics.velocity())

    def _collided(self, physics: RobotPhysics) -> bool:
        return bool(physics.ranges(diffdrive.DEFAULT.sensor_range).min() < 0.05)

    def get_reward(self, physics: RobotPhysics) -> float:
        """Progress toward the goal this step, or -1 at a collision."""
        distance = float(np.linalg.norm(self._to_goal(physics)))
        progress, self._distance = self._distance - distance, distance
        return -1.0 if self._collided(physics) else progress

    def get_termination(self, physics: RobotPhysics) -> float | None:
        """Discount 0 at the goal or at a collision."""
        at_goal = np.linalg.norm(self._to_goal(physics)) < 0.3
        return 0.0 if at_goal or self._collided(physics) else None


def velocity(seed: int | None = None, time_limit: float = 10.0) -> control.Environment:
    """Velocity tracking on open ground at the robot's 0.01 s period.

    Examples
    --------
    >>> velocity(seed=0).action_spec().maximum
    array([20., 20.])
    """
    physics = RobotPhysics.from_model(wrapper.MjModel(load_model("diffdrive")))
    return control.Environment(physics, VelocityTracking(random=seed), time_limit=time_limit,
                               control_timestep=diffdrive.DEFAULT.dt)


def navigate(seed: int | None = None, time_limit: float = 60.0) -> control.Environment:
    """Goal navigation in the walled arena with obstacles, 0.01 s period.

    Examples
    --------
    >>> navigate(seed=0).observation_spec()["ranges"].shape
    (9,)
    """
    physics = RobotPhysics.from_model(wrapper.MjModel(load_model("arena")))
    return control.Environment(physics, Navigation(random=seed), time_limit=time_limit,
                               control_timestep=diffdrive.DEFAULT.dt)
