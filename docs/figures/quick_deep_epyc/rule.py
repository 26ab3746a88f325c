"""Session 14's rule for making [400, 400] the default, on the members that finished all 3
stories: stories solved pooled against [400]'s 12 of 36 (Fisher's exact test, one-sided), the
baseline's cumulative learning steps at story 3 (mean, 95 % bootstrap interval, 100,000
resamples, numpy seed 0) against [400]'s 849,226, simplification / baseline per seed, and the
episodes at S_max in simplification's unsolved stories.

    python docs/figures/quick_deep_epyc/rule.py [docs/figures/quick_deep_epyc/runs]
"""
import csv
import sys

import numpy as np
from scipy.stats import fisher_exact

runs = sys.argv[1] if len(sys.argv) > 1 else "docs/figures/quick_deep_epyc/runs"
rows = {(c, s): list(csv.DictReader(open(f"{runs}/{c}_seed{s}/stories.csv")))
        for c in ("baseline", "simplification") for s in range(6)}
seeds = [s for s in range(6) if all(len(rows[c, s]) == 3 for c in ("baseline", "simplification"))]
solved = sum(int(r["solved"]) for c in ("baseline", "simplification") for s in seeds
             for r in rows[c, s])
n = 6 * len(seeds)
print(f"seeds {seeds}: {solved} of {n} stories solved; against 12 of 36:",
      fisher_exact([[solved, n - solved], [12, 24]], alternative="greater").pvalue)
cum = {c: np.array([int(rows[c, s][-1]["cum_steps"]) for s in seeds])
       for c in ("baseline", "simplification")}
means = np.random.default_rng(0).choice(cum["baseline"], (100_000, len(seeds))).mean(1)
print(f"baseline cumulative at story 3: {cum['baseline'].mean():,.0f} "
      f"[{np.percentile(means, 2.5):,.0f}, {np.percentile(means, 97.5):,.0f}]; "
      f"/ 849,226 = {cum['baseline'].mean() / 849_226:.2f}")
ratio = cum["simplification"] / cum["baseline"]
print("simplification / baseline per seed:", ratio.round(2).tolist(),
      f"geometric mean {np.exp(np.log(ratio).mean()):.2f}")
for s in seeds:
    episodes = list(csv.DictReader(open(f"{runs}/simplification_seed{s}/episodes.csv")))
    for r in rows["simplification", s]:
        if r["solved"] != "1":
            sizes = [float(e["target_size"]) for e in episodes if e["story"] == r["story"]]
            print(f"simplification_seed{s} story {r['story']} unsolved: "
                  f"{sum(x >= 0.0599 for x in sizes)} of {len(sizes)} episodes at S_max")
