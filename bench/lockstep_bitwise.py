"""Does member 0 of a lockstep agent of M members compute bitwise what a one-member agent with
the same seed computes? The same random batches (member 0's for the one-member agent), a random
mask of the other members, then noise-free actions.

    MUJOCO_GL=disable python bench/lockstep_bitwise.py [--hidden 400,400] [--members 6]
        [--updates 20] [--eager] [--on]

The networks' weights and biases (not the targets or Adam's moments): before session 16's
table of powers (sessions 12 to 15) a group computed the critic's output bias (one number per
member) with torch's vectorised pow, and one member with powf (RESULTS.md, session 17).
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from arm_reach.agents.ddpg import DDPG  # noqa: E402
from arm_reach.config import AgentConfig  # noqa: E402
from arm_reach.memory import Batch  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--hidden", default="400,400", help="comma-separated widths")
    p.add_argument("--members", type=int, default=6)
    p.add_argument("--updates", type=int, default=20)
    p.add_argument("--eager", action="store_true", help="the eager torch update, not compiled")
    p.add_argument("--on", action="store_true", help="go on past the first difference")
    args = p.parse_args()
    torch.set_num_threads(1)
    hidden, m = tuple(int(x) for x in args.hidden.split(",")), args.members
    cfg = AgentConfig(hidden=hidden, compile=not args.eager, update="torch")
    group, alone = DDPG(7, 2, cfg, seed=list(range(m))), DDPG(7, 2, cfg, seed=[0])
    rng = np.random.default_rng(0)
    names = [f"{net} {kind} {i}" for net in ("actor", "critic") for kind in ("weight", "bias")
             for i in range(len(group.actor.weights))]  # the order of MLP.params()

    def draw(*shape):
        return rng.standard_normal((m, 64, *shape)).astype(np.float32)

    for step in range(1, args.updates + 1):
        batch = Batch(draw(7), np.tanh(draw(2)), draw(), draw(7),
                      (rng.random((m, 64)) < 0.1).astype(np.float32))
        group.update(batch, np.array([True, *(rng.random(m - 1) < 0.5)]))
        alone.update(Batch(*(x[:1] for x in batch[:5])))
        apart = [(name, float((g[0] - a[0]).abs().max()))
                 for name, g, a in zip(names, group.actor.params() + group.critic.params(),
                                       alone.actor.params() + alone.critic.params())
                 if not torch.equal(g[0], a[0])]
        if step in (1, args.updates) or apart:
            print(f"hidden {list(hidden)}, {m} members, {'eager' if args.eager else 'compiled'},"
                  f" update {step}: weights and biases bitwise equal {not apart}"
                  + "".join(f"; {name} differs by {d:.2e}" for name, d in apart))
        if apart and not args.on:
            break
    for n in (1, 72):
        obs = rng.standard_normal((m, n, 7)).astype(np.float32)
        g, a = group.act(obs)[0], alone.act(obs[0])
        print(f"actions for {n} observation(s): bitwise equal {np.array_equal(g, a)}, "
              f"max difference {np.abs(g - a).max():.2e}")


if __name__ == "__main__":
    main()
