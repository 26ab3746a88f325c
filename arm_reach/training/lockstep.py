"""Many runs in one process, in lockstep: each member keeps its own environment, controller,
noise and random streams (its own `run_member` generator); one batched `DDPG` holds every
member's weights and optimiser state, and one pair of memory banks every member's memories,
so that the batched engine (`training.batched`) steps, stores, samples and updates all
members together. Each member's run directory is what `train` writes.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import torch

from arm_reach.agents import DDPG
from arm_reach.agents.ddpg import check_device
from arm_reach.config import Config, checked_config
from arm_reach.env import make_env
from arm_reach.errors import unstable_said
from arm_reach.io import drop_unbegun
from arm_reach.memory import MemoryBank
from arm_reach.training.batched import check_group, drive_batched
from arm_reach.training.run import build_learner, check_memory, run_member, torch_seed


def build_lockstep(configs: list[Config]) -> tuple[DDPG, list]:
    """One batched agent and one pair of memory banks for every config (they share agent.*,
    env.* and memory.*), and one learner per config driving its member."""
    check_group(configs)
    check_memory(configs[0], len(configs))
    check_device(configs[0].agent)
    obs_dim, n_act = make_env(configs[0].env.arm, seed=0, config=configs[0].env).dims
    agent = DDPG(obs_dim, n_act, configs[0].agent, seed=[torch_seed(c) for c in configs])
    banks = [MemoryBank(len(configs), configs[0].memory.capacity, obs_dim, n_act)
             for _ in range(2)]
    learners = [build_learner(c, agent.member(i), (banks[0].member(i), banks[1].member(i)))
                for i, c in enumerate(configs)]
    return agent, learners


def run_lockstep(members: list[tuple[Config, Path, bool]],
                 on_finish: Callable[[int], None] | None = None,
                 on_story: Callable[[int, dict], None] | None = None,
                 stop: Callable[[], bool] | None = None) -> list[Path]:
    """Train (or resume) every (config, run_dir, resume) member in lockstep; `on_finish(i)`
    when member i is done (or stopped: `stop()` true at one of its story boundaries),
    `on_story(i, row)` after each of its stories."""
    members = [(checked_config(c), Path(d), r) for c, d, r in members]
    configs = [c for c, _, _ in members]
    torch.set_num_threads(configs[0].torch_threads)
    made = [Path(d) for _, d, _ in members if not Path(d).exists()]
    try:
        agent, learners = build_lockstep(configs)
        runs = [run_member(lr, run_dir, resume,
                           on_story=None if on_story is None else (lambda r, i=i: on_story(i, r)),
                           stop=stop)
                for i, (lr, (_, run_dir, resume)) in enumerate(zip(learners, members))]
        with unstable_said([Path(d).name for _, d, _ in members]):
            return drive_batched(runs, learners, agent, on_finish)
    except Exception:
        # a member refused at its start (a damaged checkpoint) stops the group: the folders
        # this call made for the members before it, which hold only their config, go again
        for d in made:
            drop_unbegun(d)
        raise
