"""Many runs in one process, in lockstep: each member keeps its own environment, memories,
controller, noise and random streams (its own `run_member` generator), and one batched
`DDPG` holds every member's weights and optimiser state, so the fixed cost of a network call
is paid once per step for all members. Each member's run directory is what `train` writes.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from arm_reach.agents import DDPG
from arm_reach.config import Config, ConfigError
from arm_reach.memory import Batch
from arm_reach.training.run import build_learner, run_member, torch_seed
from arm_reach.training.stories import Act, Learn, Requests


def drive_lockstep(runs: list[Requests], agent: DDPG,
                   on_finish: Callable[[int], None] | None = None) -> list:
    """Advance every member one environment step per tick: one batched actor call for all,
    then one batched update for the members that asked for one (the others are masked out)."""
    m = len(runs)
    requests: list = [None] * m
    results: list = [None] * m
    alive = np.ones(m, bool)

    def send(i: int, value) -> None:
        try:
            requests[i] = runs[i].send(value)
        except StopIteration as stop:
            results[i], alive[i] = stop.value, False
            if on_finish is not None:
                on_finish(i)

    for i in range(m):
        send(i, None)
    obs_dim = agent.obs_dim
    while alive.any():
        idle = np.zeros(obs_dim)
        obs = np.stack([requests[i].obs if alive[i] else idle for i in range(m)])
        actions = agent.act(obs[:, None, :])[:, 0]
        for i in np.flatnonzero(alive):
            send(i, actions[i])
        learning = np.array([alive[i] and isinstance(requests[i], Learn) for i in range(m)])
        if learning.any():
            first = requests[int(np.flatnonzero(learning)[0])].batch
            batches = [requests[i].batch if learning[i] else first for i in range(m)]
            batch = Batch(*(np.stack(field) for field in zip(*batches)))
            agent.update(batch, mask=None if learning.all() else learning)
            for i in np.flatnonzero(learning):
                send(i, None)
        assert all(isinstance(requests[i], Act) for i in np.flatnonzero(alive))
    return results


def build_lockstep(configs: list[Config]) -> tuple[DDPG, list]:
    """One batched agent for every config (they share agent.* and env.arm), and one learner per
    config driving its member."""
    probe = build_learner(configs[0])
    agent = DDPG(probe.agent.obs_dim, probe.agent.action_dim, configs[0].agent,
                 seed=[torch_seed(c) for c in configs])
    return agent, [build_learner(c, agent.member(i)) for i, c in enumerate(configs)]


def run_lockstep(members: list[tuple[Config, Path, bool]],
                 on_finish: Callable[[int], None] | None = None) -> list[Path]:
    """Train (or resume) every (config, run_dir, resume) member in lockstep."""
    configs = [c for c, _, _ in members]
    first = configs[0]
    for c in configs[1:]:
        if c.agent != first.agent or c.env.arm != first.env.arm:
            raise ConfigError("lockstep members must share agent.* and env.arm (they share one "
                              "batched network); differing members can run with --workers")
    torch.set_num_threads(first.torch_threads)
    agent, learners = build_lockstep(configs)
    runs = [run_member(lr, run_dir, resume) for lr, (_, run_dir, resume)
            in zip(learners, members)]
    return drive_lockstep(runs, agent, on_finish)

