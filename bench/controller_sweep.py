"""A small sweep of the target size controller (S_max, delta+, delta-) on training targets.

    MUJOCO_GL=disable python bench/controller_sweep.py --out runs/sweep [--config paper] \
        [--stories 2] [--seed 100] [--seeds 1] [--workers 2]

Each setting is an ordinary `train` run of the first N stories (simplification condition),
beside a baseline run on the same targets and seed; the table gives the learning steps each
needed, then where each story's episodes ran (at S_max, at S_min), which says more where
stories end at the cap. Evaluation is off: only training targets are seen. Settings are in
units of the config's own S_min, so that one grid serves every arm (sizes scale with the
reach): for the 2-DoF arm (S_min 0.01 m) `spec` is SPEC section 4's first defaults, 0.04,
0.004, 0.002 (still arm_6dof's, in its units), and `large` its present ones, 0.06, 0.006, 0.003.
Finished runs are skipped and killed ones resumed, so the script can be rerun.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

SETTINGS = {  # name: (s_max, delta_plus, delta_minus), in units of S_min
    "spec": (4, 0.4, 0.2),
    "fast_shrink": (4, 0.4, 0.4),
    "large": (6, 0.6, 0.3),
    "small": (2.5, 0.25, 0.125),
}


def sizes(name: str, s_min: float) -> tuple[float, float, float]:
    return tuple(round(k * s_min, 6) for k in SETTINGS[name])


def overrides(name: str, stories: int, seed: int, s_min: float) -> list[str]:
    o = [f"story.count={stories}", f"seed={seed}", "evaluation.every=0"]
    if name == "baseline":
        return o + ["curriculum.condition=baseline"]
    s_max, dp, dm = sizes(name, s_min)
    return o + ["curriculum.condition=simplification", f"curriculum.s_max={s_max}",
                f"curriculum.delta_plus={dp}", f"curriculum.delta_minus={dm}"]


def run_one(args: tuple[str, str, Path, list[str]]) -> str:
    from arm_reach.config import load_config
    from arm_reach.training.run import train
    config_name, name, out, over = args
    if (out / "agent.pt").is_file():
        return str(out)
    train(load_config(config_name, over), out, resume=(out / "config.yaml").is_file())
    return str(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--out", default="runs/sweep")
    p.add_argument("--config", default="paper", help="config name or YAML (e.g. arm_6dof)")
    p.add_argument("--stories", type=int, default=2)
    p.add_argument("--seed", type=int, default=100, help="the first seed; not one of the "
                   "comparison's seeds (0-11)")
    p.add_argument("--seeds", type=int, default=1, help="seeds SEED..SEED+N-1")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args()
    if min(args.stories, args.seeds, args.workers) < 1:
        p.error("--stories, --seeds and --workers must be >= 1")

    from arm_reach.config import load_config
    from arm_reach.io import read_csv
    s_min = load_config(args.config).curriculum.s_min
    out = Path(args.out)
    seeds = range(args.seed, args.seed + args.seeds)
    names = ("baseline", *SETTINGS)
    folder = {(n, s): out / (n if args.seeds == 1 else f"{n}_seed{s}")
              for n in names for s in seeds}
    jobs = [(args.config, n, folder[n, s], overrides(n, args.stories, s, s_min))
            for s in seeds for n in names]
    with ProcessPoolExecutor(args.workers) as pool:
        for done in pool.map(run_one, jobs):
            print(f"done: {done}", file=sys.stderr)

    print(f"{args.config}: S_min {s_min} m; seeds {seeds.start}-{seeds.stop - 1}, first "
          f"{args.stories} stories; learning steps per story (episodes; ! = unsolved at the "
          "cap), cumulative, ratio to the baseline of the same seed")
    print(f"{'setting':<12} {'seed':>4} {'s_max':>7} {'d+':>7} {'d-':>7}  per story  cum  ratio")
    for s in seeds:
        base = int(read_csv(folder["baseline", s] / "stories.csv")[-1]["cum_steps"])
        for n in names:
            rows = read_csv(folder[n, s] / "stories.csv")
            per = " ".join(f"{int(r['steps']):>7}({r['episodes']}"
                           f"{'' if r['solved'] == '1' else '!'})" for r in rows)
            cum = int(rows[-1]["cum_steps"])
            sz = sizes(n, s_min) if n in SETTINGS else ("-", "-", "-")
            print(f"{n:<12} {s:>4} {sz[0]:>7} {sz[1]:>7} {sz[2]:>7}  {per}  {cum:>8} "
                  f"{cum / base:>6.2f}")

    # where a story ends at the cap, its steps say little: where did its episodes run?
    print("\nwhere the episodes ran, per story: episodes at S_max (success rate there), at "
          "S_min (successes), and the smallest size reached")
    for s in seeds:
        for n in names:
            s_max = sizes(n, s_min)[0] if n in SETTINGS else math.inf  # the baseline: none
            by_story: dict[int, list[tuple[float, bool]]] = defaultdict(list)
            for e in read_csv(folder[n, s] / "episodes.csv"):
                by_story[int(e["story"])].append((float(e["target_size"]), e["success"] == "1"))
            cells = []
            for sz in (by_story[k] for k in sorted(by_story)):
                low = min(x for x, _ in sz)
                at_max = [ok for x, ok in sz if x >= s_max - 1e-9]
                at_min = [ok for x, ok in sz if x <= s_min + 1e-9]
                rate = f"{sum(at_max) / len(at_max):.2f}" if at_max else "-"
                cells.append(f"{len(at_max):>4} ({rate}) {len(at_min):>4} ({sum(at_min)}) "
                             f"{low:.3g}")
            print(f"{n:<12} {s:>4}  " + "  |  ".join(cells))


if __name__ == "__main__":
    main()
