"""The batched step engine: the `Episode` requests of M members (one lockstep group, or one
ordinary run) run together, one environment step of every member per tick.

Per tick: one batched actor call, the members' noise (each from its own stream), their
physics on raw MuJoCo (the dm_control model and data of each member's environment, the same
calls `dm_control.mujoco.Physics.step` makes), reward, termination and observation for all
members at once in numpy, one indexed write per memory bank, one gather of every member's
mini-batch, and one masked update. Episode starts go through the dm_control environment
(`reset()`), so start poses are the reference's.

It computes what `stories.run_episode` (the reference, on dm_control's `Environment.step`)
computes, transition for transition: `tests/test_batched.py` checks the two for equality.
MuJoCo's warnings (an unstable simulation) are checked once per episode, at its end, rather
than after every step as dm_control does; either way the run stops with
`UnstableSimulationError`.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
from dm_control.rl.control import PhysicsError

from arm_reach.agents import DDPG
from arm_reach.config import Config, ConfigError
from arm_reach.env.physics import distance, kinematic_step
from arm_reach.env.task import joint_features, reward
from arm_reach.errors import UnstableSimulationError
from arm_reach.training.stories import Episode, Learner, Requests, relabel

UNSTABLE = ("the simulation went unstable; see env.arm's timestep and gains, and "
            "agent.actor_lr and agent.critic_lr. MuJoCo warned")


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

    def start(self, i: int, obs: np.ndarray) -> None:
        """Arm i's episode begins: its environment has just been reset, to observation `obs`."""
        self.feat[i] = obs[self.n_joint_feat:]
        self.ctrl[i] = self.arms[i].ctrl
        self.target[i] = self.arms[i].physics.target_position()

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


def check_group(configs: list[Config]) -> None:
    """Members of one batched group share the agent, the arm and task, and the memory
    settings (they share one network and one memory bank)."""
    for c in configs[1:]:
        for key in ("agent", "env", "memory"):
            if getattr(c, key) != getattr(configs[0], key):
                raise ConfigError(f"{key}: lockstep members must share {key}.* (they share one "
                                  "batched network and memory bank); differing members can run "
                                  "with --workers")


def drive_batched(runs: list[Requests], learners: list[Learner], agent: DDPG,
                  on_finish: Callable[[int], None] | None = None) -> list:
    """Run every member's run to its end, all members' steps together; returns their results."""
    check_group([lr.config for lr in learners])
    m = len(runs)
    cfg = learners[0].config
    env_cfg, batch_size = cfg.env, cfg.agent.batch_size
    local, main = learners[0].local.bank, learners[0].main.bank
    if any((lr.local.bank, lr.local.row, lr.main.bank, lr.main.row) != (local, i, main, i)
           for i, lr in enumerate(learners)) or local.members != m:
        raise ValueError("member i of a batched group must hold row i of its memory banks")
    group = RawArms([lr.env for lr in learners], agent.obs_dim)
    arms, n_act = group.arms, agent.action_dim

    obs = np.zeros((m, agent.obs_dim))
    size, sigma = np.zeros(m), np.zeros(m)
    to_main = np.zeros(m, bool)
    steps = np.zeros(m, np.int64)
    running = np.zeros(m, bool)
    traces: list = [None] * m
    warnings = np.zeros(m, np.int64)
    results: list = [None] * m
    noise = np.zeros((m, n_act))
    idx = np.zeros((m, batch_size), np.int64)

    def start(i: int, ep: Episode) -> None:
        env = learners[i].env
        env.task.target_size = ep.size
        obs[i] = env.reset().observation["observation"]
        group.start(i, obs[i])
        size[i], sigma[i], to_main[i], traces[i] = ep.size, ep.sigma, ep.to_main, ep.trace
        steps[i] = 0
        warnings[i] = arms[i].warnings()
        running[i] = True
        if ep.trace is not None:
            ep.trace.qpos.append(arms[i].qpos.copy())

    def send(i: int, reply) -> None:
        try:
            start(i, runs[i].send(reply))
        except PhysicsError as e:  # dm_control's, in member i's evaluation or episode start
            raise UnstableSimulationError(f"{UNSTABLE}: {e}", member=i) from None
        except StopIteration as stop:
            results[i], running[i] = stop.value, False
            if on_finish is not None:
                on_finish(i)

    try:
        for i in range(m):
            send(i, None)
        while running.any():
            rows = np.flatnonzero(running)
            actions = agent.act(obs[:, None, :])[:, 0]
            for i in rows:
                noise[i] = learners[i].noise_rng.uniform(-sigma[i], sigma[i], n_act)
            a = np.clip(actions[rows] + noise[rows], -1, 1)
            next_obs, dist = group.step(rows, a)
            reached = dist <= size[rows]
            r = reward(reached, env_cfg)
            local.add(rows, obs[rows], a, r, next_obs, reached, dist)
            main_rows = to_main[rows]
            if main_rows.any():
                main.add(rows[main_rows], obs[rows][main_rows], a[main_rows], r[main_rows],
                         next_obs[main_rows], reached[main_rows], dist[main_rows])
            obs[rows] = next_obs
            steps[rows] += 1
            for i in rows:
                if traces[i] is not None:
                    traces[i].qpos.append(arms[i].qpos.copy())

            learning = np.zeros(m, bool)
            learning[rows] = local.size[rows] >= batch_size
            if learning.any():
                for i in np.flatnonzero(learning):
                    idx[i] = learners[i].local.sample_indices(batch_size, learners[i].sample_rng)
                batch = local.gather(idx, distance=cfg.memory.relabel_size)
                if cfg.memory.relabel_size:
                    batch = relabel(batch, size[:, None], env_cfg)
                agent.update(batch, mask=None if learning.all() else learning)

            ended = reached | (steps[rows] >= env_cfg.max_steps)
            for j in np.flatnonzero(ended):
                i = rows[j]
                if arms[i].warnings() > warnings[i]:
                    raise UnstableSimulationError(f"{UNSTABLE}: {arms[i].warned()}", member=i)
                running[i] = False
                send(i, (bool(reached[j]), int(steps[i])))
    finally:  # one member failing (or the update) lets go of every member's run
        for run in runs:
            run.close()
    return results
