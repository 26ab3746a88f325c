"""Does a change to the update change what it computes? Runs N updates of one agent and writes
every tensor of its state and every loss to an .npz; with `--against`, compares them bit for bit
with a file that another commit wrote (run this script there with PYTHONPATH set to its tree);
exits 1 if anything differs.

The agent is a run's `checkpoint.pt` (a trained member: networks, Adam moments and step
counts, its own agent.* config, and mini-batches of its own main memory), or, without one, a
fresh agent of `--hidden` and `--members` (some masked out at random in each update) on random
batches (step counts from 1: Adam's bias corrections are largest there).

With `--native`, the C update in place of the torch one.

    MUJOCO_GL=disable python bench/same_update.py [RUN/checkpoint.pt] [--hidden 400,400]
        [--members 1] [--updates 2000] [--eager | --native] --out new.npz [--against old.npz]
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from arm_reach.agents import DDPG  # noqa: E402
from arm_reach.config import AgentConfig, from_dict  # noqa: E402
from arm_reach.memory import Batch  # noqa: E402

FIELDS = ("obs", "action", "reward", "next_obs", "terminal")


def agent_and_batches(checkpoint: Path | None, hidden: tuple[int, ...], eager: bool,
                      n: int, members: int, native: bool = False
                      ) -> tuple[DDPG, list[Batch], list]:
    """The agent, n mini-batches and n masks (None: every member updates)."""
    rng = np.random.default_rng(1)
    cfg = dict(compile=not eager, update="native" if native else "torch")
    if checkpoint is None:
        m = members
        agent = DDPG(8, 2, AgentConfig(hidden=hidden, **cfg), seed=list(range(m)))
        batches = [Batch(rng.normal(size=(m, 64, 8)).astype(np.float32),
                         rng.uniform(-1, 1, (m, 64, 2)).astype(np.float32),
                         rng.choice([-0.001, 10.0], (m, 64)).astype(np.float32),
                         rng.normal(size=(m, 64, 8)).astype(np.float32),
                         rng.choice([0.0, 1.0], (m, 64), p=[0.9, 0.1]).astype(np.float32))
                   for _ in range(n)]
        masks = [None if m == 1 else rng.random(m) < 0.8 for _ in range(n)]
        return agent, batches, masks
    ck = torch.load(checkpoint, map_location="cpu", weights_only=False)
    mem = ck["main"]
    agent = DDPG(mem["obs"].shape[1], mem["action"].shape[1],
                 replace(from_dict(ck["config"]).agent, **cfg))  # the run's own agent.*
    agent.load_state_dict(ck["agent"])
    rows = (rng.integers(0, len(mem["reward"]), 64) for _ in range(n))
    return (agent, [Batch(*(mem[f][r].astype(np.float32) for f in FIELDS)) for r in rows],
            [None] * n)


def state(agent: DDPG) -> dict[str, np.ndarray]:
    out = {}
    for k, v in agent.state_dict().items():
        for k2, v2 in (v.items() if isinstance(v, dict) else [("", v)]):
            tensors = v2 if isinstance(v2, list) else [v2]
            out[f"{k}/{k2}".rstrip("/")] = np.concatenate([t.numpy().ravel() for t in tensors])
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("checkpoint", type=Path, nargs="?", help="a run's checkpoint.pt")
    p.add_argument("--hidden", default="400,400", help="without a checkpoint: the widths")
    p.add_argument("--updates", type=int, default=2000)
    path = p.add_mutually_exclusive_group()
    path.add_argument("--eager", action="store_true", help="the eager torch update, not compiled")
    path.add_argument("--native", action="store_true", help="the C update")
    p.add_argument("--members", type=int, default=1,
                   help="without a checkpoint: members updated together, some masked out")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--against", type=Path, help="an .npz of another commit, to compare with")
    args = p.parse_args()
    torch.set_num_threads(1)
    hidden = tuple(int(x) for x in args.hidden.split(","))
    agent, batches, masks = agent_and_batches(args.checkpoint, hidden, args.eager, args.updates,
                                              args.members, args.native)
    losses = np.array([np.concatenate(agent.update(b, mask)) for b, mask in zip(batches, masks)])
    result = {**state(agent), "losses": losses}
    np.savez(args.out, **result)
    fresh = f"a fresh agent of {args.members} member(s), hidden {list(hidden)}"
    print(f"{args.updates} updates of {args.checkpoint or fresh}"
          f" ({'C' if args.native else 'eager' if args.eager else 'compiled'}), written to "
          f"{args.out}")
    if args.against is None:
        return
    old, differ = np.load(args.against), False
    for k, a in result.items():
        b = old[k]
        d = a.view(np.int32) != b.view(np.int32)
        differ |= bool(d.any())
        big = float(np.abs(np.concatenate([a[d], b[d]])).max()) if d.any() else 0.0
        print(f"  {k:22s} differing {int(d.sum()):7d} of {a.size:7d}; largest |value| among "
              f"them {big:.3g}")
    sys.exit(1 if differ else 0)  # 1: not bitwise the same (moments alone may be expected)


if __name__ == "__main__":
    main()
