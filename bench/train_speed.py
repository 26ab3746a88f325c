"""Training throughput: learning steps per second of the story loop (environment, memories,
action selection and one DDPG update per step), and the cost of one update alone.

    MUJOCO_GL=disable python bench/train_speed.py [--hidden 400] [--hidden 400,400] [--steps 3000]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from lockstep_speed import endless  # noqa: E402

from arm_reach.config import load_config  # noqa: E402
from arm_reach.training.batched import drive_batched  # noqa: E402
from arm_reach.training.run import build_learner  # noqa: E402


def measure(hidden: list[int], steps: int, compile_: bool) -> tuple[float, float]:
    config = load_config("paper", [f"agent.hidden={hidden}", "memory.capacity=200000",
                                   f"agent.compile={str(compile_).lower()}"])
    learner = build_learner(config)
    learner.env.task.target_position = np.array([5.0, 0.0, 0.0])  # unreachable: full episodes
    agent = learner.agent.agent
    drive_batched([endless(800)], [learner], agent)  # warm up (and compile)
    t = time.perf_counter()
    done = drive_batched([endless(steps)], [learner], agent)[0]
    loop = done / (time.perf_counter() - t)

    rng = np.random.default_rng(0)
    batches = [learner.local.sample(64, rng) for _ in range(50)]
    n, t = 0, time.perf_counter()
    while time.perf_counter() - t < 2.0:
        agent.update(batches[n % 50])
        n += 1
    update_ms = (time.perf_counter() - t) / n * 1e3
    return loop, update_ms


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--hidden", action="append", help="comma-separated widths (repeatable)")
    p.add_argument("--steps", type=int, default=4000, help="learning steps timed per network")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, "
          f"{args.threads} torch thread(s), batch 64")
    print(f"{'hidden':<12} {'compile':>8} {'learning steps/s':>17} {'update ms':>10}")
    for h in args.hidden or ["400", "400,400"]:
        hidden = [int(x) for x in h.split(",")]
        for compile_ in (True, False):
            loop, ms = measure(hidden, args.steps, compile_)
            print(f"{str(hidden):<12} {str(compile_).lower():>8} {loop:>17.0f} {ms:>10.3f}")


if __name__ == "__main__":
    main()
