"""Learning steps per second of M members trained in lockstep in one process (environment,
memories, action selection and one batched update per step), against one member alone.

    MUJOCO_GL=disable python bench/lockstep_speed.py [--members 12] [--hidden 400] [--ticks 2000]
        [--threads 1]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from arm_reach.agents import DDPG  # noqa: E402
from arm_reach.config import load_config  # noqa: E402
from arm_reach.training.lockstep import drive_lockstep  # noqa: E402
from arm_reach.training.run import build_learner, torch_seed  # noqa: E402
from arm_reach.training.stories import run_episode  # noqa: E402


def endless(learner, ticks: int):
    """Full-length episodes at an unreachable target until at least `ticks` steps have run;
    returns the steps run (whole episodes)."""
    done = 0
    while done < ticks:
        done += (yield from run_episode(learner, 0.01, to_main=True))[1]
    return done


def rate(members: int, hidden: list[int], ticks: int) -> float:
    configs = [load_config("paper", [f"agent.hidden={hidden}", f"seed={s}",
                                     "memory.capacity=100000"]) for s in range(members)]
    probe = build_learner(configs[0])
    agent = DDPG(probe.agent.obs_dim, probe.agent.action_dim, configs[0].agent,
                 seed=[torch_seed(c) for c in configs])
    learners = [build_learner(c, agent.member(i)) for i, c in enumerate(configs)]
    for lr in learners:
        lr.env.task.target_position = np.array([5.0, 0.0, 0.0])
    drive_lockstep([endless(lr, 200) for lr in learners], agent)  # warm up past one batch
    t = time.perf_counter()
    steps = drive_lockstep([endless(lr, ticks) for lr in learners], agent)
    return sum(steps) / (time.perf_counter() - t)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--members", type=int, default=12)
    p.add_argument("--hidden", default="400")
    p.add_argument("--ticks", type=int, default=2000, help="environment steps per member")
    p.add_argument("--threads", type=int, default=1, help="torch threads of the one process")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    hidden = [int(x) for x in args.hidden.split(",")]
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, "
          f"{args.threads} torch thread(s), hidden {hidden}, batch 64")
    one = rate(1, hidden, args.ticks)
    many = rate(args.members, hidden, args.ticks)
    print(f"1 member            : {one:8.0f} learning steps/s")
    print(f"{args.members} members lockstep: {many:8.0f} learning steps/s together "
          f"({many / one:.1f}x one member)")


if __name__ == "__main__":
    main()
