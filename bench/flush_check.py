"""Does flushing subnormal floats to zero change what the C update computes? From each of the
six members' `checkpoint.pt` of one condition of a comparison folder, run N updates on
mini-batches of their own main memories twice, subnormals kept and flushed
(`torch.set_flush_denormal`, which sets the calling thread's mode), and compare every tensor of
the state bit for bit.

Run it on a commit before 277dab3: from that commit on the C update flushes subnormals itself,
whatever the caller's mode, and the two runs are the same run (docs/PERFORMANCE.md, session 6).
The torch update flushes too since session 16; `bench/same_update.py` compares it with an
earlier commit's.

    MUJOCO_GL=disable python bench/flush_check.py DIR CONDITION [--updates 20000]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from arm_reach.agents import DDPG
from arm_reach.config import AgentConfig
from arm_reach.memory import Batch

FIELDS = ("obs", "action", "reward", "next_obs", "terminal")


def run(cks: list[dict], updates: int, flush: bool) -> tuple[dict, np.ndarray]:
    torch.set_flush_denormal(flush)
    mems = [c["main"] for c in cks]
    agent = DDPG(mems[0]["obs"].shape[1], mems[0]["action"].shape[1],
                 AgentConfig(hidden=(cks[0]["agent"]["actor"][0].shape[-1],)),
                 seed=list(range(len(cks))))
    for i, c in enumerate(cks):
        agent.load_state_dict(c["agent"], member=i)
    rng = np.random.default_rng(1)
    losses = []
    for _ in range(updates):
        rows = [rng.integers(0, len(m["reward"]), 64) for m in mems]
        batch = Batch(*(np.stack([m[f][r] for m, r in zip(mems, rows)]).astype(np.float32)
                        for f in FIELDS))
        losses.append(np.concatenate(agent.update(batch)))
    torch.set_flush_denormal(False)
    state = {}
    for k, v in agent.state_dict().items():
        for k2, v2 in (v.items() if isinstance(v, dict) else [("", v)]):
            if isinstance(v2, list):
                state[f"{k}/{k2}".rstrip("/")] = np.concatenate([t.numpy().ravel() for t in v2])
    return state, np.array(losses)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("dir", type=Path)
    p.add_argument("condition")
    p.add_argument("--updates", type=int, default=20000)
    args = p.parse_args()
    torch.set_num_threads(1)
    paths = sorted(args.dir.glob(f"{args.condition}_seed*/checkpoint.pt"))
    cks = [torch.load(q, map_location="cpu", weights_only=False) for q in paths]
    (kept, l0), (flushed, l1) = (run(cks, args.updates, f) for f in (False, True))
    print(f"{len(cks)} members of {args.dir}/{args.condition}, {args.updates} updates each")
    for k in kept:
        a, b = kept[k], flushed[k]
        if a.dtype != np.float32:
            continue
        d = a.view(np.int32) != b.view(np.int32)
        big = float(np.abs(np.concatenate([a[d], b[d]])).max()) if d.any() else 0.0
        print(f"  {k:22s} differing {int(d.sum()):6d} of {a.size}; "
              f"largest |value| among them {big:.3g}")
    print("losses identical:", np.array_equal(l0, l1))


if __name__ == "__main__":
    main()
