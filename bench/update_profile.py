"""Where one DDPG update's time goes, by torch operation: the eager torch update of M members,
timed, then profiled over 20 updates (torch.profiler, self CPU time per operation), on random
batches of the 2-DoF arm's shapes (obs 8, action 2, batch 64), one thread.

    MUJOCO_GL=disable python bench/update_profile.py [--hidden 400,400] [--members 6]

The eager update runs one operation per call, so the table attributes its time; the compiled
update fuses the elementwise ones (the Adam step) and cannot be attributed the same way.
"""

from __future__ import annotations

import argparse
import time

import torch
from torch.profiler import ProfilerActivity, profile
from update_speed import random_batches  # bench/ is on sys.path: the script's folder

from arm_reach.agents import DDPG
from arm_reach.config import AgentConfig


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--hidden", default="400,400")
    p.add_argument("--members", type=int, default=6)
    p.add_argument("--rows", type=int, default=12, help="operations listed")
    args = p.parse_args()
    torch.set_num_threads(1)
    hidden = tuple(int(x) for x in args.hidden.split(","))
    m = args.members
    agent = DDPG(8, 2, AgentConfig(hidden=hidden, update="torch", compile=False),
                 seed=list(range(m)))
    batches = random_batches(m)
    for i in range(10):
        agent.update(batches[i % 8])
    t = time.perf_counter()
    for i in range(30):
        agent.update(batches[i % 8])
    print(f"hidden {list(hidden)}, {m} members, eager torch update: "
          f"{(time.perf_counter() - t) / 30 / m * 1e6:.0f} us per member")
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for i in range(20):
            agent.update(batches[i % 8])
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=args.rows))


if __name__ == "__main__":
    main()
