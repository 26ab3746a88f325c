"""Raw MuJoCo handles of dm_control environments of the arm, stepped as `Environment.step`
steps them, several at once: the fast path of the batched training engine and of
evaluation. It reads the same model and data as the environment (MjData is reused, so views
stay valid), and computes what the environment computes (`tests/test_batched.py`)."""

from __future__ import annotations

import mujoco
import numpy as np
from dm_control.rl.control import PhysicsError

from arm_reach.env.physics import distance, kinematic_step
from arm_reach.env.task import joint_features


class RawArm:
    """Raw MuJoCo handles of one environment's physics (views stay valid: MjData is reused)."""

    def __init__(self, env):
        physics = env.physics
        ids = physics._ids
        self.physics = physics
        self.model, self.data = physics.model.ptr, physics.data.ptr
        self.qpos = self.data.qpos
        self.ctrl = self.data.ctrl
        self.tip = self.data.site_xpos[ids["fingertip"]]
        self.qidx, self.dofs = ids["qpos"], ids["dofs"]
        self.kinematic = physics.kinematic
        self.n_sub = env._n_sub_steps
        self.euler = self.model.opt.integrator != int(mujoco.mjtIntegrator.mjINT_RK4)

    def warnings(self) -> int:
        return sum(w.number for w in self.data.warning)

    def warned(self) -> str:
        """MuJoCo's warnings since the episode began (its reset clears them), by name."""
        return ", ".join(f"{mujoco.mjtWarning(k).name} (info {w.lastinfo})"
                         for k, w in enumerate(self.data.warning) if w.number)

    def step(self) -> None:
        """`ArmPhysics.step(n_sub)`: dm_control's legacy step, or the kinematic one."""
        m, d = self.model, self.data
        if self.kinematic:
            kinematic_step(m, d, self.qidx, self.dofs)
        elif self.euler:
            mujoco.mj_step2(m, d)
            if self.n_sub > 1:
                mujoco.mj_step(m, d, self.n_sub - 1)
        else:
            mujoco.mj_step(m, d, self.n_sub)
        mujoco.mj_step1(m, d)


class RawArms:
    """The arms of several environments (`RawArm` each), stepped as `Environment.step` steps
    each one: the task's `before_step` (an action moves the servo targets by `scale` of it,
    within the servo bounds), the physics, and the next observation. An episode's target and
    its features are read at `start`, after the environment's reset: fixed within it."""

    def __init__(self, envs: list, obs_dim: int):
        self.arms = [RawArm(env) for env in envs]
        physics = self.arms[0].physics
        self.lo, self.hi = physics.servo_bounds
        self.scale = envs[0].task._scale
        self.n_joint_feat = 2 * physics.n_joints
        self.ctrl = np.zeros((len(envs), len(self.arms[0].ctrl)))
        self.target = np.zeros((len(envs), 3))
        self.feat = np.zeros((len(envs), obs_dim - self.n_joint_feat))
        self.warnings = np.zeros(len(envs), np.int64)

    def start(self, i: int, obs: np.ndarray) -> None:
        """Arm i's episode begins: its environment has just been reset, to observation `obs`."""
        self.feat[i] = obs[self.n_joint_feat:]
        self.ctrl[i] = self.arms[i].ctrl
        self.target[i] = self.arms[i].physics.target_position()
        self.warnings[i] = self.arms[i].warnings()

    def step(self, rows: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Arms `rows` take actions `a` (in [-1, 1], one row each): their next observations,
        and their fingertips' distances to their targets."""
        self.ctrl[rows] = np.clip(self.ctrl[rows] + a * self.scale, self.lo, self.hi)
        q = np.empty((len(rows), len(self.arms[0].qidx)))
        tip = np.empty((len(rows), 3))
        for j, i in enumerate(rows):
            arm = self.arms[i]
            arm.ctrl[:] = self.ctrl[i]
            arm.step()
            q[j] = arm.qpos[arm.qidx]
            tip[j] = arm.tip
        obs = np.concatenate([joint_features(q), self.feat[rows]], axis=1)
        return obs, distance(tip, self.target[rows])

    def check(self, i: int) -> None:
        """Raise dm_control's `PhysicsError` if MuJoCo warned in arm i since its episode began
        (once an episode, at its end, where dm_control checks after every step)."""
        if self.arms[i].warnings() > self.warnings[i]:
            raise PhysicsError(self.arms[i].warned())
