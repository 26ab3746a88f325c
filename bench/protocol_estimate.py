"""Extrapolate a partly run comparison to the whole protocol: the learning steps of the stories
finished so far, per condition, scaled to every story of every member, over a throughput.

    python bench/protocol_estimate.py runs/paper_full --rate 4000 [--stories 72]

--rate is learning steps per second for all members together (bench/lockstep_speed.py).
The estimate assumes every later story costs what the finished ones cost on average. Only
finished stories count: a story still running when the run stopped is not in stories.csv, and
the long stories are the ones most likely to be still running, so a partial run biases the
estimate low.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from arm_reach.io import read_csv


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("out", type=Path, help="a compare folder (OUT/CONDITION_seedN/stories.csv)")
    p.add_argument("--rate", type=float, required=True,
                   help="learning steps per second, all members together")
    p.add_argument("--stories", type=int, default=72, help="stories per member (default 72)")
    args = p.parse_args()
    runs = sorted(d for d in args.out.iterdir() if (d / "config.yaml").is_file())
    if not runs:
        raise SystemExit(f"{args.out}: no member run directories")
    per_condition: dict[str, list[int]] = {}
    print(f"{'member':<24} {'stories':>7} {'solved':>6} {'mean steps/story':>17}")
    for d in runs:
        rows = read_csv(d / "stories.csv") if (d / "stories.csv").is_file() else []
        steps = [int(r["steps"]) for r in rows]
        per_condition.setdefault(d.name.rsplit("_seed", 1)[0], []).extend(steps)
        mean = f"{np.mean(steps):,.0f}" if steps else "-"
        print(f"{d.name:<24} {len(rows):>7} {sum(int(r['solved']) for r in rows):>6} {mean:>17}")
    total = 0.0
    for cond, steps in sorted(per_condition.items()):
        members = sum(d.name.startswith(cond + "_seed") for d in runs)
        if not steps:
            raise SystemExit(f"{cond}: no finished story to extrapolate from")
        work = np.mean(steps) * args.stories * members
        total += work
        print(f"{cond}: {len(steps)} finished stories, mean {np.mean(steps):,.0f} learning "
              f"steps; {members} members x {args.stories} stories = {work / 1e6:,.1f} M steps")
    hours = total / args.rate / 3600
    print(f"whole protocol (extrapolated): {total / 1e6:,.1f} M learning steps; at "
          f"{args.rate:,.0f} steps/s, {hours:,.1f} h (finished stories only: biased low)")


if __name__ == "__main__":
    main()
