"""The paper's claims, one by one, against a comparison folder (both conditions, several seeds):
what the paper says, and what the runs show at the last story every run reached (or --story).

    python bench/paper_claims.py runs/paper_consecutive [--story K] [--seed 0]

Each row sets simplification beside the baseline: the means over runs with 95 % bootstrap
intervals (over seeds), the difference of the means with its interval, and a two-sided
permutation test of "no difference" (exact over every split of the runs; scipy). The claims
(Kerzel et al. 2018, section IV and the captions of Figures 5-7):
- "learns about twice as fast as the baseline" (Fig. 7), "a 50% percent average acceleration":
  cumulative learning steps at the story, as a ratio;
- "a better reach-for-grasp accuracy" (Figs. 5 and 6): success on the training and the test
  targets, at the story and averaged over every story up to it (the area under the figure's
  curve, per run);
- "a more stable learning result", and forgetting "of already learned policies" (Fig. 5):
  the mean fall in training success from one story's evaluation to the next (only falls
  count), and the spread over seeds of the final test success;
- stories left unsolved within the step cap, and the reliability (fine-tune success) of the
  solved ones: the paper reports neither, since its stories have no cap.
"""

from __future__ import annotations

import argparse
from math import comb
from pathlib import Path

import numpy as np
from scipy.stats import permutation_test

from arm_reach.report import _column, bootstrap_ci, load_comparison, ratio_ci

CONDITIONS = ("simplification", "baseline")


def per_run(runs: list[dict], n: int) -> dict[str, np.ndarray]:
    """One number per run for each measure, over its first n stories."""
    train, test = (_column(runs, c)[:, :n] for c in ("train_success", "test_success"))
    solved = _column(runs, "solved")[:, :n]
    rel = _column(runs, "reliability")[:, :n]
    falls = np.clip(train[:, :-1] - train[:, 1:], 0, None) if n > 1 else np.zeros((len(runs), 1))
    return {
        "cum_steps": _column(runs, "cum_steps")[:, n - 1],
        "train_at": train[:, -1], "test_at": test[:, -1],
        "train_mean": np.nanmean(train, 1), "test_mean": np.nanmean(test, 1),
        "falls": np.nanmean(falls, 1),
        "unsolved": n - np.nansum(solved, 1),
        "reliability": np.array([np.nanmean(r) if np.isfinite(r).any() else np.nan for r in rel]),
    }


def diff(a: np.ndarray, b: np.ndarray, rng: np.random.Generator, seed: int, digits: int
         ) -> str:
    """mean(a) - mean(b) [95 % bootstrap interval], p (two-sided permutation)."""
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if len(a) < 2 or len(b) < 2:
        return "-"
    boot = [rng.choice(a, len(a)).mean() - rng.choice(b, len(b)).mean() for _ in range(2000)]
    lo, hi = np.percentile(boot, [2.5, 97.5])
    exact = comb(len(a) + len(b), len(a)) <= 10**6
    p = permutation_test((a, b), lambda x, y, axis: x.mean(axis) - y.mean(axis),
                         vectorized=True, permutation_type="independent",
                         n_resamples=np.inf if exact else 100_000, random_state=seed).pvalue
    return f"{a.mean() - b.mean():+.{digits}f} [{lo:+.{digits}f}, {hi:+.{digits}f}], p = {p:.3f}"


def mean_ci(v: np.ndarray, rng: np.random.Generator, digits: int) -> str:
    v = v[np.isfinite(v)]
    if not len(v):
        return "-"
    lo, hi = bootstrap_ci(v, rng)
    return f"{v.mean():,.{digits}f} [{lo:,.{digits}f}, {hi:,.{digits}f}]"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("comparison", type=Path, help="a folder of CONDITION_seedN runs")
    p.add_argument("--story", type=int, help="take every run at this story (default: the last "
                   "story every run reached)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap and permutation seed")
    args = p.parse_args()
    try:
        runs = load_comparison(args.comparison)
    except (OSError, ValueError) as e:
        raise SystemExit(str(e)) from None
    missing = [c for c in CONDITIONS if c not in runs]
    if missing:
        raise SystemExit(f"{args.comparison}: no {missing[0]!r} runs (has {sorted(runs)})")
    reached = min(len(r["stories"]) for c in CONDITIONS for r in runs[c])
    if args.story is not None and not 1 <= args.story <= reached:
        p.error(f"--story: every run reached stories 1..{reached}, got {args.story}")
    n = args.story or reached
    rng = np.random.default_rng(args.seed)
    s, b = (per_run(sorted(runs[c], key=lambda r: r["seed"]), n) for c in CONDITIONS)
    ratio = ratio_ci(s["cum_steps"], b["cum_steps"], rng)
    print(f"At story {n} ({len(runs['simplification'])} simplification runs, "
          f"{len(runs['baseline'])} baseline runs; every run reached story {reached}).\n")
    print("| the paper says | measure | simplification | baseline | difference (simplification "
          "- baseline) |")
    print("| --- | --- | --- | --- | --- |")
    print(f"| about twice as fast (Fig. 7): a ratio of about 0.5 | cumulative learning steps at "
          f"story {n} | {mean_ci(s['cum_steps'], rng, 0)} | {mean_ci(b['cum_steps'], rng, 0)} "
          f"| ratio {ratio[0]:.2f} [{ratio[1]:.2f}, {ratio[2]:.2f}] |")
    rows = [
        ("better accuracy (Fig. 5)", f"training success at story {n}", "train_at", 2),
        ("better accuracy (Fig. 5)", f"training success, mean over stories 1-{n}",
         "train_mean", 3),
        ("better accuracy (Fig. 6)", f"test success at story {n}", "test_at", 2),
        ("better accuracy (Fig. 6)", f"test success, mean over stories 1-{n}", "test_mean", 3),
        ("more stable; forgetting at new stories (Fig. 5)",
         "mean fall in training success from one story to the next", "falls", 3),
        ("(not reported: no cap)", f"stories unsolved of {n}", "unsolved", 1),
        ("(not reported)", "reliability: fine-tune success of the solved stories",
         "reliability", 2),
    ]
    for claim, what, key, digits in rows:
        print(f"| {claim} | {what} | {mean_ci(s[key], rng, digits)} | "
              f"{mean_ci(b[key], rng, digits)} | {diff(s[key], b[key], rng, args.seed, digits)} |")
    sd = [float(np.nanstd(x["test_at"], ddof=1)) for x in (s, b)]
    print(f"| more stable | spread over seeds of the test success at story {n} (standard "
          f"deviation) | {sd[0]:.3f} | {sd[1]:.3f} | - |")
    print("\nIntervals: 95 % bootstrap over runs; p: two-sided permutation test over runs.")


if __name__ == "__main__":
    main()
