"""Where one DDPG update's time goes, by torch operation: the eager torch update of M members,
timed, then profiled over 20 updates (torch.profiler, self CPU time per operation), on random
batches of the 2-DoF arm's shapes (obs 8, action 2, batch 64), one thread.

    MUJOCO_GL=disable python bench/update_profile.py [--hidden 400,400] [--members 6]
        [--compiled] [--run DIR]

The eager update runs one operation per call, so the table attributes its time. With
`--compiled`, the compiled update, by kernel: its matrix products (`aoti_torch_cpu_bmm_out`)
and its fused loops (`graph_0_cpp_fused_...`, named by the operations fused, the Adam steps
among them). With `--run DIR`, the members are trained ones, on batches of their own memories
(as in bench/update_speed.py: their Adam moments hold subnormal floats).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
import torch._inductor.config
from torch.profiler import ProfilerActivity, profile
from update_speed import random_batches, trained  # bench/ is on sys.path: the script's folder

from arm_reach.agents import DDPG
from arm_reach.config import AgentConfig


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--hidden", default="400,400")
    p.add_argument("--members", type=int, default=6)
    p.add_argument("--rows", type=int, default=12, help="operations listed")
    p.add_argument("--compiled", action="store_true", help="the compiled update, by kernel")
    p.add_argument("--run", type=Path, help="a comparison folder: profile its trained members")
    args = p.parse_args()
    torch.set_num_threads(1)
    hidden = tuple(int(x) for x in args.hidden.split(","))
    m = args.members
    if args.compiled:
        torch._inductor.config.cpp.enable_kernel_profile = True  # a profiler record per kernel
    states, batches = trained(args.run, m, hidden) if args.run else (None, random_batches(m))
    agent = DDPG(batches[0].obs.shape[-1], batches[0].action.shape[-1],
                 AgentConfig(hidden=hidden, update="torch", compile=args.compiled),
                 seed=list(range(m)))
    for i, state in enumerate(states or []):
        agent.load_state_dict(state, member=i)
    for i in range(10):
        agent.update(batches[i % 8])
    t = time.perf_counter()
    for i in range(30):
        agent.update(batches[i % 8])
    print(f"hidden {list(hidden)}, {m} members, {'compiled' if args.compiled else 'eager'} "
          f"torch update{' of trained members' if args.run else ''}: "
          f"{(time.perf_counter() - t) / 30 / m * 1e6:.0f} us per member")
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for i in range(20):
            agent.update(batches[i % 8])
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=args.rows))


if __name__ == "__main__":
    main()
