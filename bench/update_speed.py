"""The DDPG update alone: microseconds per member and update, for M members updated in one call,
with the torch update (compiled) and the C update (agent.update=native), on random batches of
the 2-DoF arm's shapes (obs 8, action 2, batch 64), one thread.

    MUJOCO_GL=disable python bench/update_speed.py [--members 1,6,12,24] [--hidden 400]
        [--seconds 2]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import torch

from arm_reach.agents import DDPG
from arm_reach.config import AgentConfig
from arm_reach.memory import Batch


def per_member(members: int, hidden: tuple[int, ...], update: str, seconds: float) -> float:
    agent = DDPG(8, 2, AgentConfig(hidden=hidden, update=update), seed=list(range(members)))
    rng = np.random.default_rng(0)
    batches = [Batch(rng.normal(size=(members, 64, 8)).astype(np.float32),
                     rng.uniform(-1, 1, (members, 64, 2)).astype(np.float32),
                     rng.choice([-0.001, 10.0], (members, 64)).astype(np.float32),
                     rng.normal(size=(members, 64, 8)).astype(np.float32),
                     rng.choice([0.0, 1.0], (members, 64), p=[0.9, 0.1]).astype(np.float32))
               for _ in range(8)]
    for i in range(30):  # warm up (and compile)
        agent.update(batches[i % 8])
    n, t = 0, time.perf_counter()
    while time.perf_counter() - t < seconds:
        agent.update(batches[n % 8])
        n += 1
    return (time.perf_counter() - t) / n / members * 1e6


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--members", default="1,6,12,24")
    p.add_argument("--hidden", default="400")
    p.add_argument("--seconds", type=float, default=2.0, help="timed per measurement")
    args = p.parse_args()
    torch.set_num_threads(1)
    hidden = tuple(int(x) for x in args.hidden.split(","))
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, "
          f"1 thread, hidden {list(hidden)}, batch 64, obs 8, action 2")
    print(f"{'members':>7} {'torch (us/member)':>18} {'native (us/member)':>19} {'ratio':>6}")
    for m in (int(x) for x in args.members.split(",")):
        t, c = (per_member(m, hidden, u, args.seconds) for u in ("torch", "native"))
        print(f"{m:>7} {t:>18.0f} {c:>19.0f} {t / c:>6.2f}")


if __name__ == "__main__":
    main()
