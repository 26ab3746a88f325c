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

import numpy as np
from dm_control.rl.control import PhysicsError

from arm_reach.agents import DDPG
from arm_reach.config import Config, ConfigError
from arm_reach.env.raw import RawArms
from arm_reach.env.task import reward
from arm_reach.errors import UNSTABLE, UnstableSimulationError
from arm_reach.training.stories import Episode, Learner, Requests, relabel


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
    results: list = [None] * m
    noise = np.zeros((m, n_act))
    idx = np.zeros((m, batch_size), np.int64)

    def start(i: int, ep: Episode) -> None:
        obs[i] = learners[i].start(ep)
        group.start(i, obs[i])
        size[i], sigma[i], to_main[i], traces[i] = ep.size, ep.sigma, ep.to_main, ep.trace
        steps[i] = 0
        running[i] = True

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
                noise[i] = learners[i].noise(sigma[i])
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
                try:
                    group.check(i)
                except PhysicsError as e:
                    raise UnstableSimulationError(f"{UNSTABLE}: {e}", member=i) from None
                running[i] = False
                send(i, (bool(reached[j]), int(steps[i])))
    finally:  # one member failing (or the update) lets go of every member's run
        for run in runs:
            run.close()
    return results
