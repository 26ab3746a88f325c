"""How long a finished comparison would have taken in one sitting on idle cores, by a model:
each lockstep group's members advance together, one learning step each per tick, at the rate
that `bench/lockstep_speed.py` measured for a group of that size; a member that finishes
leaves its group smaller. The members' learning steps are their stories.csv's; the groups are
those `compare --lockstep --workers P` deals from the start (`compare.deal`: in turn, in the
order of `--conditions` then seed).

    python bench/tail_model.py ~/runs/paper_shallow_seeds0 --rates 6:12428,3:9790,2:8690,1:5990

--rates: members in one process:learning steps/s of that process (a half of lockstep_speed's
two-process figure); sizes between are interpolated linearly. The model leaves out what the
bench does not run (the evaluations after each story, checkpoints, a resume's start) and what
ran beside the comparison, so it bounds the time from below.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from arm_reach.io import read_csv


def group_time(steps: list[int], rate) -> float:
    """Seconds for one group whose members need `steps` learning steps each."""
    t, done = 0.0, 0
    left = sorted(steps)
    for i, s in enumerate(left):
        k = len(left) - i  # members still running
        t += (s - done) * k / rate(k)
        done = s
    return t


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("out", type=Path, help="a finished compare folder")
    p.add_argument("--rates", required=True, help="K:RATE,... for K members in one process")
    p.add_argument("--processes", type=int, default=2)
    p.add_argument("--conditions", default="baseline,simplification")
    args = p.parse_args()
    known = sorted((int(k), float(r)) for k, r in (x.split(":") for x in args.rates.split(",")))
    def rate(k: int) -> float:
        return float(np.interp(k, [k for k, _ in known], [r for _, r in known]))
    names = [d.name for c in args.conditions.split(",")
             for d in sorted(args.out.glob(f"{c}_seed*"), key=lambda d: int(d.name.rsplit(
                 "seed", 1)[1]))]
    steps = {n: sum(int(r["steps"]) for r in read_csv(args.out / n / "stories.csv"))
             for n in names}
    groups = [names[g::args.processes] for g in range(args.processes)]  # dealt in turn
    times = []
    for g in groups:
        t = group_time([steps[n] for n in g], rate)
        times.append(t)
        print(f"group {', '.join(g)}: {sum(steps[n] for n in g):,} learning steps, "
              f"{t:,.0f} s ({t / 3600:.2f} h)")
    total = sum(steps.values())
    print(f"all {len(names)} members: {total:,} learning steps; the longest group "
          f"{max(times) / 3600:.2f} h; with every group full throughout, "
          f"{total / (args.processes * rate(len(groups[0]))) / 3600:.2f} h")


if __name__ == "__main__":
    main()
