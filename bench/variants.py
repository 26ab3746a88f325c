"""One table of variants against one baseline: each row a comparison folder's condition, with
cumulative learning steps at the last story every run finished, the ratio to the baseline's
(95 % bootstrap interval over seeds), stories solved, reliability, and train and test success;
then stories solved per run against the baseline's: the difference of the means with its 95 %
bootstrap interval, and a permutation test of "more solved than the baseline" (exact, over every
split of the runs, one-sided; scipy.stats.permutation_test; above a million splits, 100,000
random ones).

    python bench/variants.py --baseline runs/quick:baseline \
        "paper (simplification)=runs/quick:simplification" \
        "relabel=runs/quick_relabel:simplification" [--seed 0]

A row is LABEL=DIR:CONDITION (split at its last "="), or LABEL=DIR:CONDITION+DIR:CONDITION
to pool the runs of several folders (e.g. a replication on new seeds with the original). Runs
that have not finished every story are taken at the last story all runs of that row and the
baseline reached (or at --story, if earlier), and the table says which story that is.
"""

from __future__ import annotations

import argparse
from math import comb
from pathlib import Path

import numpy as np
from scipy.stats import permutation_test

from arm_reach.report import (
    _column,
    _fmt_ci,
    _nanmean,
    bootstrap_ci,
    load_comparison,
    ratio_ci,
)


def _runs(specs: str) -> list[dict]:
    out: list[dict] = []
    for spec in specs.split("+"):
        folder, _, condition = spec.rpartition(":")
        try:
            runs = load_comparison(Path(folder))
        except (OSError, ValueError) as e:
            raise SystemExit(str(e)) from None
        if condition not in runs:
            raise SystemExit(f"{spec}: no {condition!r} runs in {folder} (has {sorted(runs)})")
        out += sorted(runs[condition], key=lambda r: r["seed"])
    seeds = [r["seed"] for r in out]
    if len(set(seeds)) < len(seeds):
        raise SystemExit(f"{specs}: a seed appears twice ({sorted(seeds)}); pool different seeds")
    return out


def _solved_per_run(runs: list[dict], n: int) -> np.ndarray:
    return np.array([sum(row["solved"] == "1" for row in r["stories"][:n]) for r in runs], float)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--baseline", required=True,
                   help="[LABEL=]DIR:CONDITION of the runs every row is set against")
    p.add_argument("rows", nargs="+", metavar="LABEL=DIR:CONDITION")
    p.add_argument("--seed", type=int, default=0, help="bootstrap and permutation seed")
    p.add_argument("--story", type=int, help="take every row at this story at the latest (e.g. "
                   "3, to set quick-protocol variants beside the first stories of a longer run)")
    args = p.parse_args()
    if args.story is not None and args.story < 1:
        p.error(f"--story: stories are numbered from 1, got {args.story}")
    cap = args.story or 10**9
    rng = np.random.default_rng(args.seed)
    ref_label, _, ref_spec = args.baseline.rpartition("=")
    ref_label = ref_label or "baseline"
    base = _runs(ref_spec)
    rows = [(ref_label, base)] + [(label, _runs(spec)) for label, _, spec in
                                  (r.rpartition("=") for r in args.rows)]
    print(f"| variant | runs | at story | cumulative learning steps | ratio to {ref_label} "
          "| stories solved | reliability | train success | test success |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, runs in rows:
        n = min(cap, *(len(r["stories"]) for r in runs + base))
        cum = np.array([float(r["stories"][n - 1]["cum_steps"]) for r in runs])
        base_cum = np.array([float(r["stories"][n - 1]["cum_steps"]) for r in base])
        ratio = ratio_ci(cum, base_cum, rng)
        solved = int(_solved_per_run(runs, n).sum())
        rel = np.array([_nanmean(v) for v in _column(runs, "reliability")[:, :n]])
        tr, te = (_column(runs, c)[:, n - 1] for c in ("train_success", "test_success"))
        ratio_s = "1" if runs is base else f"{ratio[0]:.2f} [{ratio[1]:.2f}, {ratio[2]:.2f}]"
        print(f"| {label} | {len(runs)} | {n} | {_fmt_ci(cum.mean(), *bootstrap_ci(cum, rng))} "
              f"| {ratio_s} | {solved} of {n * len(runs)} "
              f"| {_fmt_ci(_nanmean(rel), *bootstrap_ci(rel, rng), 2)} "
              f"| {_fmt_ci(_nanmean(tr), *bootstrap_ci(tr, rng), 2)} "
              f"| {_fmt_ci(_nanmean(te), *bootstrap_ci(te, rng), 2)} |")
    print(f"\n| variant | at story | stories solved per run ({ref_label}'s after 'against') "
          f"| more than {ref_label} per run | p (one-sided permutation) |")
    print("| --- | --- | --- | --- | --- |")
    for label, runs in rows[1:]:
        n = min(cap, *(len(r["stories"]) for r in runs + base))
        a, b = _solved_per_run(runs, n), _solved_per_run(base, n)
        diff = np.array([rng.choice(a, len(a)).mean() - rng.choice(b, len(b)).mean()
                         for _ in range(2000)])
        lo, hi = np.percentile(diff, [2.5, 97.5])
        exact = comb(len(a) + len(b), len(a)) <= 10**6
        test = permutation_test((a, b), lambda x, y, axis: x.mean(axis) - y.mean(axis),
                                vectorized=True, permutation_type="independent",
                                alternative="greater", n_resamples=np.inf if exact else 100_000,
                                random_state=args.seed)
        print(f"| {label} | {n} | {', '.join(str(int(v)) for v in a)} against "
              f"{', '.join(str(int(v)) for v in b)} | {a.mean() - b.mean():.2f} "
              f"[{lo:.2f}, {hi:.2f}] | {test.pvalue:.3f}{'' if exact else ' (100,000 splits)'} |")
    print("\nreliability: the fine-tune success rate of a run's solved stories, averaged over "
          "the runs with a solved story ('-' where none was solved)")


if __name__ == "__main__":
    main()
