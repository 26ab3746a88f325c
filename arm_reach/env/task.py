"""The reaching task: dm_control hooks only; it never steps the simulation."""

from __future__ import annotations

import collections

import dm_env
import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from arm_reach.config import EnvConfig
from arm_reach.env.physics import ArmPhysics


def target_features(offset: np.ndarray, reach: float, frame: str) -> np.ndarray:
    """Target relative to the base: polar [sin, cos, r/R] or spherical
    [sin az, cos az, sin el, cos el, r/R] (SPEC section 2). `offset` may be (..., 3)."""
    x, y, z = offset[..., 0], offset[..., 1], offset[..., 2]
    rho = np.hypot(x, y)
    az = np.arctan2(y, x)
    if frame == "polar":
        return np.stack([np.sin(az), np.cos(az), rho / reach], axis=-1)
    el = np.arctan2(z, rho)
    r = np.sqrt(rho**2 + z**2)
    return np.stack([np.sin(az), np.cos(az), np.sin(el), np.cos(el), r / reach], axis=-1)


def joint_features(q: np.ndarray) -> np.ndarray:
    """[sin q0, cos q0, sin q1, cos q1, ...]; `q` may be (..., n)."""
    f = np.stack([np.sin(q), np.cos(q)], axis=-1)
    return f.reshape(*f.shape[:-2], -1)


MAX_START_DRAWS = 1000  # start poses drawn before a too-large target is refused


def _has_text(value) -> bool:
    """Whether a number or point was given as text ("0.02"), which numpy would read."""
    try:
        return np.asarray(value).dtype.kind in "SU"
    except (TypeError, ValueError):  # not an array at all: the caller says so
        return False


def draw_start(physics: ArmPhysics, random: np.random.RandomState) -> bool:
    """Put the arm at rest at a uniform random pose outside the target that `physics` holds;
    False if all MAX_START_DRAWS draws started inside it."""
    ranges = physics.joint_ranges()
    for _ in range(MAX_START_DRAWS):
        physics.set_pose(random.uniform(ranges[:, 0], ranges[:, 1]))
        if not physics.reached():
            return True
    return False


def reward(reached, config: EnvConfig) -> np.ndarray:
    """The task's reward (SPEC section 2) where the fingertip reached the target or not
    (`reached` a bool or an array of them): the success reward, or the step penalty."""
    return np.where(reached, config.success_reward, -config.step_penalty)


class ReachTask(base.Task):
    """Reach a target whose position and radius are plain attributes applied at `reset()`.

    An action in [-1, 1]^n moves each servo set-point by `action * action_deg` degrees,
    clipped to the joint's range. Reaching (distance <= the radius the model holds) gives
    `success_reward` and ends the episode with discount 0; every other step costs
    `step_penalty`.
    """

    def __init__(self, config: EnvConfig = EnvConfig(), random=None):
        super().__init__(random=random)
        self.config = config
        self.target_position = np.zeros(3)
        self.target_size = 0.01
        self._scale = np.deg2rad(config.action_deg)

    def reseed(self, seed: int) -> None:
        """Replace the random stream of start poses (used by evaluation)."""
        self._random = np.random.RandomState(seed)

    def action_spec(self, physics: ArmPhysics) -> specs.BoundedArray:
        n = physics.n_joints
        return specs.BoundedArray((n,), np.float64, -np.ones(n), np.ones(n), name="action")

    @property
    def target_position(self) -> np.ndarray:
        """The target's centre in the world frame (m), shape (3,): applied at `reset()`. Any
        finite point is taken, one out of reach too (an episode that cannot succeed, as tests
        of the joints use); the Gymnasium face refuses those."""
        return self._target_position

    @target_position.setter
    def target_position(self, value) -> None:
        try:
            v = None if _has_text(value) else np.array(value, dtype=float)
        except (TypeError, ValueError):
            v = None
        if v is None or v.shape != (3,) or not np.isfinite(v).all():
            raise ValueError("target_position: a point (x, y, z) in metres, three finite "
                             f"numbers; got {value!r}")
        self._target_position = v

    @property
    def target_size(self) -> float:
        """The target's radius (m), a finite number > 0: applied at `reset()`."""
        return self._target_size

    @target_size.setter
    def target_size(self, value) -> None:
        try:
            v = None if _has_text(value) else np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            v = None
        if (v is None or v.ndim != 0 or np.asarray(value).dtype == bool
                or not (np.isfinite(v) and v > 0)):  # (True is not a radius of 1 m)
            raise ValueError(f"target_size: a radius in metres, one finite number > 0; got "
                             f"{value!r}")
        self._target_size = float(v)

    def initialize_episode(self, physics: ArmPhysics) -> None:
        physics.set_target(self.target_position, self.target_size)
        if not draw_start(physics, self.random):
            raise ValueError(f"target_size {self.target_size} at {self.target_position}: the "
                             f"fingertip started inside the target in {MAX_START_DRAWS} draws; "
                             "the target covers (nearly) the whole workspace (curriculum.s_min "
                             "and s_max set the target's radius)")
        super().initialize_episode(physics)

    def before_step(self, action, physics: ArmPhysics) -> None:
        try:
            a = np.asarray(action, float)
        except (TypeError, ValueError):
            a = None
        if a is None or a.shape != (physics.n_joints,) or not np.isfinite(a).all():
            raise ValueError(f"action: {physics.n_joints} finite numbers in [-1, 1] (larger "
                             f"ones are clipped), one per joint; got {action!r}")
        a = np.clip(a, -1.0, 1.0)
        lo, hi = physics.servo_bounds
        physics.data.ctrl[:] = np.clip(physics.data.ctrl + a * self._scale, lo, hi)

    def get_observation(self, physics: ArmPhysics) -> collections.OrderedDict:
        q = physics.joint_angles()
        offset = physics.target_position() - physics.base_position()
        parts = [joint_features(q), target_features(offset, physics.reach, physics.target_frame)]
        if self.config.observe_size:
            parts.append([physics.target_size() / physics.reach])
        return collections.OrderedDict(observation=np.concatenate(parts))

    def get_reward(self, physics: ArmPhysics) -> float:
        return float(reward(physics.reached(), self.config))

    def get_termination(self, physics: ArmPhysics) -> float | None:
        return 0.0 if physics.reached() else None


class ReachEnvironment(control.Environment):
    """`control.Environment` whose time limit never hides a reach: a success on the last
    step is still terminal (discount 0); a plain time-limit end keeps discount 1."""

    @property
    def dims(self) -> tuple[int, int]:
        """(observation size, action size): the shapes of the networks that drive it."""
        return self.observation_spec()["observation"].shape[0], self.action_spec().shape[0]

    def step(self, action) -> dm_env.TimeStep:
        ts = super().step(action)
        if ts.last() and ts.discount == 1.0 and self.physics.reached():
            ts = ts._replace(discount=0.0)
        return ts
