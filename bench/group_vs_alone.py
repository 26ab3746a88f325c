"""Does a lockstep group compute, for each of its members, the run that member computes alone?
Story 1 of each member, capped at --steps learning steps, trained once in one lockstep group
(`compare --lockstep`'s path) and once alone (`arm-reach train`'s), then compared: episodes.csv
and stories.csv row by row (all but the wall time, as bench/same_run.py does), and the trained
actor and critic bit for bit (not their targets or Adam's moments). The group and the runs
alone are trained one after the other in this one process (compare's workers and train each
start a process of their own).

`tests/test_compare.py` checks this on tiny networks over a few hundred steps; this is the
check at the default config's sizes ([400, 400]), where a run of thousands of updates may
part on one bit. The default group is session 12's first group of the [400, 400] quick
protocol (docs/RESULTS.md, session 17):

    MUJOCO_GL=disable python bench/group_vs_alone.py --steps 10000 --out /tmp/gva

(`--report` compares the runs already in OUT again, without training. Run it as a script
from the checkout: it imports bench/same_run.py.)
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

import torch  # noqa: E402
from same_run import compare_runs  # noqa: E402

from arm_reach.compare import members, run_group  # noqa: E402
from arm_reach.config import parse_override, sets_key  # noqa: E402
from arm_reach.io import read_csv  # noqa: E402
from arm_reach.training.run import train  # noqa: E402


def first_episode_apart(a: Path, b: Path) -> str:
    """How many rows of episodes.csv two runs share before they part, if they part."""
    ea, eb = (read_csv(d / "episodes.csv") for d in (a, b))
    i = next((i for i, (x, y) in enumerate(zip(ea, eb)) if x != y), min(len(ea), len(eb)))
    if i == len(ea) == len(eb):
        return f"all {i} episodes the same"
    if i == min(len(ea), len(eb)):
        return f"the same for {i} episodes, then one run has more"
    return f"the same for {i} episodes, then apart"


def same_networks(a: Path, b: Path) -> str:
    """'bitwise equal', or how many of the actor's and critic's tensors differ, and by how
    much."""
    x, y = (torch.load(p / "agent.pt", weights_only=False)["agent"] for p in (a, b))
    pairs = [(s, t) for name in ("actor", "critic") for s, t in zip(x[name], y[name])]
    bad = [float((s - t).abs().max()) for s, t in pairs if not torch.equal(s, t)]
    return "bitwise equal" if not bad else (f"{len(bad)} of {len(pairs)} tensors differ, by up "
                                            f"to {max(bad):.2e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="quick")
    ap.add_argument("--seeds", default="0,2,4", help="comma-separated seeds")
    ap.add_argument("--conditions", default="baseline,simplification")
    ap.add_argument("--steps", type=int, default=10000, help="story 1's cap (story.max_steps)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY.SUB=VALUE",
                    help="another override for every member (repeatable)")
    ap.add_argument("--out", type=Path, required=True,
                    help="a new folder for the runs (with --report: the folder they are in)")
    ap.add_argument("--report", action="store_true", help="compare the runs in OUT, train none")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    own = {"story.count": "1", "story.max_steps": str(args.steps)}  # unless --set gives them
    given = [parse_override(t) for t in args.set]
    over = [f"{k}={v}" for k, v in own.items() if not any(sets_key(g, k) for g in given)]
    over += args.set
    todo = [m for m in members(args.config, max(seeds) + 1, args.conditions.split(","), over)
            if m.config.seed in seeds]
    if not args.report:
        (args.out / "group").mkdir(parents=True)
        run_group(todo, args.out / "group")
        for m in todo:
            train(m.config, args.out / "alone" / m.name)
    print(f"{args.config}, story 1 capped at {args.steps:,} steps, hidden "
          f"{list(todo[0].config.agent.hidden)}, a group of {len(todo)} against each alone:")
    for m in todo:
        a, b = args.out / "group" / m.name, args.out / "alone" / m.name
        diff = compare_runs(a, b)[2]
        print(f"  {m.name:22s} {first_episode_apart(a, b)}; "
              f"{'stories.csv and episodes.csv the same' if diff is None else diff}; "
              f"networks {same_networks(a, b)}")


if __name__ == "__main__":
    main()
