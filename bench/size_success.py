"""Where a comparison's episodes ran, and how often they reached the target there: per
condition, the episodes and the success rate in bands of target radius, over all runs and
stories (or one story, or a range of them), and the longest run of consecutive successes at
S_min.

    python bench/size_success.py runs/quick [--story 1 | --story 11-20] [--band 0.01]
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

from arm_reach.report import load_comparison


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("out", type=Path, help="a comparison folder (CONDITION_seedN runs)")
    p.add_argument("--story", help="only the runs' N-th story (from 1), or stories A-B")
    p.add_argument("--band", type=float, default=0.01, help="band width in metres")
    args = p.parse_args()
    first = last = None
    if args.story is not None:
        a, _, b = args.story.partition("-")
        try:
            first, last = int(a), int(b or a)
        except ValueError:
            p.error(f"--story: N or A-B, got {args.story!r}")
        if not 1 <= first <= last:
            p.error(f"--story: stories are numbered from 1, A <= B; got {args.story!r}")
    try:
        comparison = load_comparison(args.out)
    except (OSError, ValueError) as e:
        raise SystemExit(str(e)) from None
    for cond, runs in sorted(comparison.items()):
        bands: dict[int, list[int]] = defaultdict(lambda: [0, 0])
        streaks = []
        for r in runs:
            numbers = [row["story"] for row in r["stories"]]
            if first is not None:
                if len(numbers) < first:
                    continue
                numbers = numbers[first - 1:last]
            s_min = min(float(e["target_size"]) for e in r["episodes"])
            for number in numbers:
                best = run = 0
                for e in (e for e in r["episodes"] if e["story"] == number):
                    size, ok = float(e["target_size"]), e["success"] == "1"
                    band = bands[int(size / args.band + 1e-6)]
                    band[0] += 1
                    band[1] += ok
                    at_min = size <= s_min + 1e-9 and e["phase"] != "fine_tune"
                    run = run + 1 if (ok and at_min) else 0
                    best = max(best, run)
                streaks.append(best)
        scope = f"story {args.story}" if args.story else "all stories"
        if first is not None and first != last:
            scope = f"stories {first}-{last}, as far as each run got"
        print(f"{cond} ({len(runs)} runs, {scope}):")
        for b in sorted(bands):
            n, k = bands[b]
            print(f"  radius {b * args.band:.3f}-{(b + 1) * args.band:.3f} m: {n:6d} episodes, "
                  f"success {k / n:.2f}")
        print(f"  longest run of successes at S_min before the fine-tune phase, per story: "
              f"{sorted(streaks)}")


if __name__ == "__main__":
    main()
