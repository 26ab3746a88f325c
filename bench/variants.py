"""One table of variants against one baseline: each row a comparison folder's condition, with
cumulative learning steps at the last story every run finished, the ratio to the baseline's
(95 % bootstrap interval over seeds), stories solved, reliability, and train and test success.

    python bench/variants.py --baseline runs/quick:baseline \
        "paper (simplification)=runs/quick:simplification" \
        "relabel=runs/quick_relabel:simplification" [--seed 0]

A row is LABEL=DIR:CONDITION. Runs that have not finished every story are taken at the last
story all runs of that row and the baseline reached, and the table says which story that is.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from arm_reach.report import _column, _fmt_ci, _nanmean, bootstrap_ci, load_runs, ratio_ci


def _runs(spec: str) -> tuple[str, list[dict]]:
    folder, _, condition = spec.rpartition(":")
    runs = load_runs(Path(folder))
    if condition not in runs:
        raise SystemExit(f"{spec}: no {condition!r} runs in {folder} (has {sorted(runs)})")
    return folder, runs[condition]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--baseline", required=True, help="DIR:CONDITION of the baseline runs")
    p.add_argument("rows", nargs="+", metavar="LABEL=DIR:CONDITION")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    args = p.parse_args()
    rng = np.random.default_rng(args.seed)
    _, base = _runs(args.baseline)
    rows = [("baseline", base)] + [(label, _runs(spec)[1]) for label, _, spec in
                                   (r.partition("=") for r in args.rows)]
    print("| variant | runs | at story | cumulative learning steps | ratio to baseline "
          "| stories solved | reliability | train success | test success |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, runs in rows:
        n = min(len(r["stories"]) for r in runs + base)
        cum = np.array([float(r["stories"][n - 1]["cum_steps"]) for r in runs])
        base_cum = np.array([float(r["stories"][n - 1]["cum_steps"]) for r in base])
        ratio = ratio_ci(cum, base_cum, rng)
        solved = sum(row["solved"] == "1" for r in runs for row in r["stories"][:n])
        rel = np.array([_nanmean(v) for v in _column(runs, "reliability")[:, :n]])
        tr, te = (_column(runs, c)[:, n - 1] for c in ("train_success", "test_success"))
        ratio_s = "1" if runs is base else f"{ratio[0]:.2f} [{ratio[1]:.2f}, {ratio[2]:.2f}]"
        print(f"| {label} | {len(runs)} | {n} | {_fmt_ci(cum.mean(), *bootstrap_ci(cum, rng))} "
              f"| {ratio_s} | {solved} of {n * len(runs)} "
              f"| {_fmt_ci(_nanmean(rel), *bootstrap_ci(rel, rng), 2)} "
              f"| {_fmt_ci(_nanmean(tr), *bootstrap_ci(tr, rng), 2)} "
              f"| {_fmt_ci(_nanmean(te), *bootstrap_ci(te, rng), 2)} |")
    print("\nreliability: the fine-tune success rate of a run's solved stories, averaged over "
          "the runs with a solved story ('-' where none was solved)")


if __name__ == "__main__":
    main()
