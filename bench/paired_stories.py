"""Story by story, two sets of runs side by side, seed by seed. The same seed gives the same
target order, so story k of two runs of one seed is the same target: a pair. Counts the pairs
that both solved, that only one solved, and that neither did; for the pairs both solved, the
ratio of their learning steps (second / first; geometric mean, with a 95 % bootstrap interval
over the pairs).

    python bench/paired_stories.py runs/paper_consecutive [--block 10] [--seed 0]
        (a comparison folder's two conditions: simplification against baseline)
    python bench/paired_stories.py runs/quick:baseline runs/quick_deep:baseline
        (any two DIR:CONDITION, e.g. one condition on two networks)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from arm_reach.report import load_comparison


def _runs(spec: str) -> tuple[str, dict[int, dict]]:
    folder, sep, condition = spec.rpartition(":")
    if not sep or not folder:
        raise SystemExit(f"{spec}: expected DIR:CONDITION (e.g. runs/quick:baseline)")
    try:
        runs = load_comparison(Path(folder))
    except (OSError, ValueError) as e:
        raise SystemExit(str(e)) from None
    if condition not in runs:
        raise SystemExit(f"{spec}: no {condition!r} runs in {folder} (has {sorted(runs)})")
    return spec, {r["seed"]: r for r in runs[condition]}


def pairs(first: dict[int, dict], second: dict[int, dict]
          ) -> list[tuple[int, int, bool, bool, float, float]]:
    """(seed, story, first solved, second solved, first's steps, second's steps)."""
    rows = []
    for seed in sorted(first.keys() & second.keys()):
        for sa, sb in zip(first[seed]["stories"], second[seed]["stories"]):  # both finished
            if (sa["target_x"], sa["target_y"]) != (sb["target_x"], sb["target_y"]):
                raise SystemExit(f"seed {seed}, story {sa['story']}: the two runs have "
                                 "different targets; not a comparison of one target order")
            rows.append((seed, int(sa["story"]), sa["solved"] == "1", sb["solved"] == "1",
                         float(sa["steps"]), float(sb["steps"])))
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("runs", nargs="+", metavar="OUT | DIR:CONDITION DIR:CONDITION",
                   help="a comparison folder with both conditions, or two DIR:CONDITION "
                        "(the second set against the first)")
    p.add_argument("--block", type=int, default=10, help="stories per row (default 10)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    args = p.parse_args()
    if len(args.runs) == 1:
        specs = [f"{args.runs[0]}:baseline", f"{args.runs[0]}:simplification"]
        labels = ["baseline", "simplification"]
    elif len(args.runs) == 2:
        specs = labels = args.runs
    else:
        p.error(f"give one folder or two DIR:CONDITION, got {len(args.runs)} arguments")
    if args.block < 1:
        p.error(f"--block: at least 1 story a row, got {args.block}")
    (name_a, a), (name_b, b) = (_runs(s) for s in specs)
    rng = np.random.default_rng(args.seed)
    rows = pairs(a, b)
    if not rows:
        raise SystemExit(f"no story finished by both {name_a} and {name_b} for one seed")
    first, second = labels
    print(f"| stories | pairs | both solved | only {second} | only {first} | neither "
          f"| steps ratio where both solved ({second} / {first}) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    last = max(r[1] for r in rows)
    blocks = [(lo, min(lo + args.block - 1, last)) for lo in range(1, last + 1, args.block)]
    for lo, hi in blocks + ([(1, last)] if len(blocks) > 1 else []):  # then all of them
        sel = [r for r in rows if lo <= r[1] <= hi]
        both = [(sa, sb) for _, _, oa, ob, sa, sb in sel if oa and ob]
        solved = [(oa, ob) for _, _, oa, ob, _, _ in sel]
        counts = [solved.count(k) for k in ((True, True), (False, True), (True, False),
                                            (False, False))]
        if both:
            logs = np.log([sb / sa for sa, sb in both])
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
