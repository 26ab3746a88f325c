"""Story by story, each seed's two conditions side by side. The same seed gives both conditions
the same target order, so story k of baseline_seedS and of simplification_seedS is the same
target: a pair. Counts the pairs that both solved, that only one solved, and that neither did;
for the pairs both solved, the ratio of their learning steps (simplification / baseline;
geometric mean, with a 95 % bootstrap interval over the pairs).

    python bench/paired_stories.py runs/paper_consecutive [--block 10] [--seed 0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from arm_reach.report import load_runs


def pairs(out: Path) -> list[tuple[int, int, bool, bool, float, float]]:
    """(seed, story, baseline solved, simplification solved, baseline steps, simpl. steps)."""
    runs = load_runs(out)
    missing = {"baseline", "simplification"} - set(runs)
    if missing:
        raise SystemExit(f"{out}: no {sorted(missing)} runs")
    base = {r["seed"]: r for r in runs["baseline"]}
    rows = []
    for r in runs["simplification"]:
        b = base.get(r["seed"])
        if b is None:
            continue
        for sb, ss in zip(b["stories"], r["stories"]):  # the stories both have finished
            if (sb["target_x"], sb["target_y"]) != (ss["target_x"], ss["target_y"]):
                raise SystemExit(f"seed {r['seed']}, story {sb['story']}: the two conditions "
                                 "have different targets; not a comparison of one config")
            rows.append((r["seed"], int(sb["story"]), sb["solved"] == "1", ss["solved"] == "1",
                         float(sb["steps"]), float(ss["steps"])))
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("out", type=Path, help="a comparison folder with both conditions")
    p.add_argument("--block", type=int, default=10, help="stories per row (default 10)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    args = p.parse_args()
    rng = np.random.default_rng(args.seed)
    rows = pairs(args.out)
    if not rows:
        raise SystemExit(f"{args.out}: no story finished by both conditions of one seed")
    print("| stories | pairs | both solved | only simplification | only baseline | neither "
          "| steps ratio where both solved (simplification / baseline) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    last = max(r[1] for r in rows)
    blocks = [(a, min(a + args.block - 1, last)) for a in range(1, last + 1, args.block)]
    for lo, hi in blocks + [(1, last)]:
        sel = [r for r in rows if lo <= r[1] <= hi]
        both = [(b, s) for _, _, ob, os_, b, s in sel if ob and os_]
        solved = [(ob, os_) for _, _, ob, os_, _, _ in sel]
        counts = [solved.count(k) for k in ((True, True), (False, True), (True, False),
                                            (False, False))]
        if both:
            logs = np.log([s / b for b, s in both])
            boot = [rng.choice(logs, len(logs)).mean() for _ in range(2000)]
            ci = np.exp(np.percentile(boot, [2.5, 97.5]))
            ratio = f"{np.exp(logs.mean()):.2f} [{ci[0]:.2f}, {ci[1]:.2f}]"
        else:
            ratio = "-"
        label = f"{lo}-{hi}" + (" (all)" if (lo, hi) == (1, last) and len(blocks) > 1 else "")
        print(f"| {label} | {len(sel)} | {counts[0]} | {counts[1]} | {counts[2]} | {counts[3]} "
              f"| {ratio} |")


if __name__ == "__main__":
    main()
