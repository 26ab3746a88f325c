"""The DDPG update alone: microseconds per member and update, for M members updated in one call,
with the torch update (compiled) and the C update (agent.update=native), on random batches of
the 2-DoF arm's shapes (obs 8, action 2, batch 64), one thread.

With `--run DIR`, the members are instead trained ones: the first M members' `checkpoint.pt`
in a comparison folder (networks and Adam moments as the run left them), on mini-batches of
their own main memories. Trained members' Adam moments hold subnormal floats, which fresh
ones do not (docs/PERFORMANCE.md, session 6).

    MUJOCO_GL=disable python bench/update_speed.py [--members 1,6,12,24] [--hidden 400]
        [--seconds 2] [--run DIR]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np
import torch

from arm_reach.agents import DDPG
from arm_reach.config import AgentConfig
from arm_reach.memory import Batch


def random_batches(members: int) -> list[Batch]:
    rng = np.random.default_rng(0)
    return [Batch(rng.normal(size=(members, 64, 8)).astype(np.float32),
                  rng.uniform(-1, 1, (members, 64, 2)).astype(np.float32),
                  rng.choice([-0.001, 10.0], (members, 64)).astype(np.float32),
                  rng.normal(size=(members, 64, 8)).astype(np.float32),
                  rng.choice([0.0, 1.0], (members, 64), p=[0.9, 0.1]).astype(np.float32))
            for _ in range(8)]


def trained(run: Path, members: int, hidden: tuple[int, ...]) -> tuple[list[dict], list[Batch]]:
    """The first `members` checkpoints under `run` (sorted by folder name: a comparison's
    baseline members first), and 8 mini-batches of 64 from each one's main memory."""
    paths = sorted(run.glob("*/checkpoint.pt"))[:members]
    if len(paths) < members:
        raise SystemExit(f"--run: {run} has {len(paths)} member checkpoints, --members asks "
                         f"for {members}")
    cks = [torch.load(p, map_location="cpu", weights_only=False) for p in paths]
    have = tuple(w.shape[-1] for w in cks[0]["agent"]["actor"][:len(hidden)])
    if len(cks[0]["agent"]["actor"]) != 2 * (len(hidden) + 1) or have != hidden:
        raise SystemExit(f"--hidden: {run}'s networks have other hidden layers than {list(hidden)}")
    rng = np.random.default_rng(0)
    batches = []
    for _ in range(8):
        rows = [rng.integers(0, len(c["main"]["reward"]), 64) for c in cks]
        batches.append(Batch(*(np.stack([c["main"][f][i] for c, i in zip(cks, rows)])
                               .astype(np.float32)
                               for f in ("obs", "action", "reward", "next_obs", "terminal"))))
    return [c["agent"] for c in cks], batches


def per_member(members: int, hidden: tuple[int, ...], update: str, seconds: float,
               run: Path | None = None) -> float:
    if run is None:
        states, batches, obs_dim = None, random_batches(members), 8
    else:
        states, batches = trained(run, members, hidden)
        obs_dim = batches[0].obs.shape[-1]
    agent = DDPG(obs_dim, batches[0].action.shape[-1], AgentConfig(hidden=hidden, update=update),
                 seed=list(range(members)))
    for i, state in enumerate(states or []):
        agent.load_state_dict(state, member=i)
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
    p.add_argument("--run", type=Path, help="a comparison folder: time its trained members")
    args = p.parse_args()
    torch.set_num_threads(1)
    hidden = tuple(int(x) for x in args.hidden.split(","))
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, "
          f"1 thread, hidden {list(hidden)}, batch 64, "
          + (f"trained members of {args.run}" if args.run else "obs 8, action 2, fresh members"))
    print(f"{'members':>7} {'torch (us/member)':>18} {'native (us/member)':>19} {'ratio':>6}")
    for m in (int(x) for x in args.members.split(",")):
        t, c = (per_member(m, hidden, u, args.seconds, args.run) for u in ("torch", "native"))
        print(f"{m:>7} {t:>18.0f} {c:>19.0f} {t / c:>6.2f}")


if __name__ == "__main__":
    main()
