"""MemoryBank.gather (one flat `take` per field) against the broadcast indexing it replaced in
session 18 (`field[arange(M)[:, None], idx]`): microseconds per gather of a mini-batch of 64
for each of M members, from full memories of a million transitions; and whether the two pick
the same elements.

    MUJOCO_GL=disable python bench/gather_speed.py [--members 6] [--capacity 1000000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from arm_reach.memory import FIELDS, MemoryBank


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--members", type=int, default=6)
    p.add_argument("--capacity", type=int, default=1_000_000)
    p.add_argument("--repeats", type=int, default=3000)
    args = p.parse_args()
    m_, c, b = args.members, args.capacity, 64
    rng = np.random.default_rng(0)
    bank = MemoryBank(m_, c, 8, 2)  # the 2-DoF arm's shapes
    for f in FIELDS:
        a = getattr(bank, f)
        a[...] = rng.random(a.shape).astype(a.dtype)
    bank.size[:] = c
    rows = np.arange(m_)[:, None]

    def broadcast(idx):
        return [getattr(bank, f)[rows, idx] for f in FIELDS]

    def gather(idx):
        return list(bank.gather(idx))

    for f in (broadcast, gather) * 2:  # twice, the first round warming the caches
        f(rng.integers(0, c, (m_, b)))
        t = time.perf_counter()
        for _ in range(args.repeats):
            f(rng.integers(0, c, (m_, b)))
        us = (time.perf_counter() - t) / args.repeats * 1e6
        print(f"{f.__name__:9s}: {us:6.1f} us per gather of {m_} members ({us / m_:.1f} a member)")
    idx = rng.integers(0, c, (m_, b))
    print("the same elements:", all(np.array_equal(x, y) for x, y in zip(broadcast(idx),
                                                                          gather(idx))))


if __name__ == "__main__":
    main()
