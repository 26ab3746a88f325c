"""Learning steps per second of M members trained in lockstep on the batched engine
(environment, memories, action selection and one batched update per step), against one
member alone (the same engine, M = 1). With --processes P the
M members are dealt into P lockstep groups, one process each (what `compare --lockstep
--workers P` does), and the figure is their sum over the same timed interval.

    MUJOCO_GL=disable python bench/lockstep_speed.py [--members 12] [--processes 2]
        [--hidden 400] [--ticks 2000] [--threads 1] [--compile true] [--update auto]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import platform
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from arm_reach.config import load_config  # noqa: E402
from arm_reach.training.batched import drive_batched  # noqa: E402
from arm_reach.training.lockstep import build_lockstep  # noqa: E402
from arm_reach.training.stories import Episode  # noqa: E402


def endless(ticks: int):
    """Full-length episodes (at an unreachable target) until at least `ticks` steps have run;
    returns the steps run (whole episodes)."""
    done = 0
    while done < ticks:
        done += (yield Episode(0.01, True, 0.05))[1]
    return done


def group_rate(members: int, hidden: list[int], ticks: int, compile_: bool, threads: int,
               seed0: int = 0, barrier=None, update: str = "auto"
               ) -> tuple[int, float, float]:
    """(steps, start, end) of `members` members in lockstep in this process, timed after a
    warm-up (and after `barrier`, when several processes are timed together)."""
    torch.set_num_threads(threads)
    configs = [load_config("paper", [f"agent.hidden={hidden}", f"seed={s}",
                                     "memory.capacity=100000",
                                     f"agent.compile={str(compile_).lower()}",
                                     f"agent.update={update}"])
               for s in range(seed0, seed0 + members)]
    agent, learners = build_lockstep(configs)
    for lr in learners:
        lr.env.task.target_position = np.array([5.0, 0.0, 0.0])
    drive_batched([endless(200) for _ in learners], learners, agent)  # warm up (and compile)
    if barrier is not None:
        barrier.wait()
    t = time.time()
    steps = drive_batched([endless(ticks) for _ in learners], learners, agent)
    return sum(steps), t, time.time()


def rate(members: int, processes: int, hidden: list[int], ticks: int, compile_: bool,
         threads: int, update: str) -> float:
    if processes == 1:
        steps, t0, t1 = group_rate(members, hidden, ticks, compile_, threads, 0, None, update)
        return steps / (t1 - t0)
    sizes = [len(range(i, members, processes)) for i in range(processes)]
    ctx = mp.get_context("spawn")
    with ctx.Manager() as manager, ctx.Pool(processes) as pool:
        barrier = manager.Barrier(processes)
        jobs = [pool.apply_async(group_rate, (n, hidden, ticks, compile_, threads, 100 * i,
                                              barrier, update)) for i, n in enumerate(sizes)]
        results = [j.get() for j in jobs]
    return (sum(r[0] for r in results) / (max(r[2] for r in results) -
                                          min(r[1] for r in results)))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--members", type=int, default=12)
    p.add_argument("--processes", type=int, default=1, help="lockstep groups, one process each")
    p.add_argument("--hidden", default="400")
    p.add_argument("--ticks", type=int, default=2000, help="environment steps per member")
    p.add_argument("--threads", type=int, default=1, help="torch threads per process")
    p.add_argument("--compile", choices=["true", "false"], default="true",
                   help="agent.compile (default true, the default of the config)")
    p.add_argument("--update", choices=["auto", "torch", "native"], default="auto",
                   help="agent.update (default auto, the default of the config)")
    args = p.parse_args()
    hidden = [int(x) for x in args.hidden.split(",")]
    compile_ = args.compile == "true"
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, "
          f"{args.threads} torch thread(s) per process, hidden {hidden}, batch 64, "
          f"compile {args.compile}, update {args.update}")
    one = rate(1, 1, hidden, args.ticks, compile_, args.threads, args.update)
    many = rate(args.members, args.processes, hidden, args.ticks, compile_, args.threads,
                args.update)
    print(f"1 member{'':20}: {one:8.0f} learning steps/s")
    print(f"{args.members} members, {args.processes} process(es): {many:8.0f} learning steps/s "
          f"together ({many / one:.1f}x one member)")


if __name__ == "__main__":
    main()
