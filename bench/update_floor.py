"""The floor under one DDPG update: its FLOPs over the matrix-multiply rate measured here.

    python bench/update_floor.py [--hidden 400] [--threads 1]

Counts the multiply-adds of the eight network passes of one update (batch 64): target actor
and critic forward; critic forward and backward (weights and biases); actor forward, critic
forward and its backward to the action; actor backward. Then times torch.bmm at the shapes the
update uses and at a large square size, and prints the floor and the measured update.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import torch


def flops(obs: int, act: int, hidden: list[int], batch: int = 64) -> float:
    def fwd(sizes):
        return sum(2 * batch * a * b for a, b in zip(sizes[:-1], sizes[1:]))
    actor = fwd([obs, *hidden, act])
    critic = fwd([obs + act, *hidden, 1])
    # forward = F; backward to weights and input = 2F; backward to input only ~ F
    return actor + critic + critic + 2 * critic + actor + critic + critic + 2 * actor


def rate(m: int, k: int, n: int, seconds: float = 1.0) -> float:
    a, b = torch.rand(1, m, k), torch.rand(1, k, n)
    for _ in range(10):
        torch.bmm(a, b)
    count, t = 0, time.perf_counter()
    while time.perf_counter() - t < seconds:
        torch.bmm(a, b)
        count += 1
    return 2 * m * k * n * count / (time.perf_counter() - t)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--hidden", default="400")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    hidden = [int(x) for x in args.hidden.split(",")]
    f = flops(7, 2, hidden)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, "
          f"{args.threads} thread(s)")
    print(f"one update, hidden {hidden}, batch 64: {f / 1e6:.2f} MFLOP")
    shapes = [(64, 9, 400), (64, 400, 400), (9, 64, 400), (1024, 1024, 1024)]
    for m, k, n in shapes:
        big = rate(m, k, n)  # the last, 1024^3, is the large-matrix rate the floor uses
        print(f"bmm {m}x{k} @ {k}x{n}: {big / 1e9:7.1f} GFLOP/s")
    print(f"floor at the large-matrix rate: {f / big * 1e6:.1f} us per update")

    from arm_reach.agents.ddpg import DDPG
    from arm_reach.config import AgentConfig
    from arm_reach.memory import Batch
    rng = np.random.default_rng(0)
    b = Batch(rng.random((64, 7), dtype=np.float32), rng.uniform(-1, 1, (64, 2)).astype(
        np.float32), rng.random(64, dtype=np.float32), rng.random((64, 7), dtype=np.float32),
        np.zeros(64, np.float32))
    for update in ("torch", "native"):
        agent = DDPG(7, 2, AgentConfig(hidden=tuple(hidden), update=update))
        for _ in range(50):
            agent.update(b)
        n, t = 0, time.perf_counter()
        while time.perf_counter() - t < 2.0:
            agent.update(b)
            n += 1
        print(f"measured update, agent.update={update}: "
              f"{(time.perf_counter() - t) / n * 1e6:.0f} us")


if __name__ == "__main__":
    main()
