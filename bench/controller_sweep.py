"""A small sweep of the target size controller (S_max, delta+, delta-) on training targets.

    MUJOCO_GL=disable python bench/controller_sweep.py --out runs/sweep [--stories 2] \
        [--seed 100] [--workers 2]

Each setting is an ordinary `train` run of the first N stories (simplification condition),
beside a baseline run on the same targets; the table gives the learning steps each needed.
Finished runs are skipped and killed ones resumed, so the script can be rerun.
"""

from __future__ import annotations

import argparse
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

SETTINGS = {  # name: (s_max, delta_plus, delta_minus)
    "spec": (0.04, 0.004, 0.002),
    "fast_shrink": (0.04, 0.004, 0.004),
    "large": (0.06, 0.006, 0.003),
}


def overrides(name: str, stories: int, seed: int) -> list[str]:
    o = [f"story.count={stories}", f"seed={seed}", "evaluation.every=0"]
    if name == "baseline":
        return o + ["curriculum.condition=baseline"]
    s_max, dp, dm = SETTINGS[name]
    return o + [f"curriculum.s_max={s_max}", f"curriculum.delta_plus={dp}",
                f"curriculum.delta_minus={dm}"]


def run_one(args: tuple[str, Path, list[str]]) -> str:
    from arm_reach.config import load_config
    from arm_reach.training.run import train
    name, out, over = args
    if (out / "agent.pt").is_file():
        return name
    config = load_config("paper", over)
    train(config, out, resume=(out / "config.yaml").is_file())
    return name


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--out", default="runs/sweep")
    p.add_argument("--stories", type=int, default=2)
    p.add_argument("--seed", type=int, default=100, help="not one of the comparison's seeds")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args()
    out = Path(args.out)
    jobs = [(n, out / n, overrides(n, args.stories, args.seed))
            for n in ("baseline", *SETTINGS)]
    with ProcessPoolExecutor(args.workers) as pool:
        for name in pool.map(run_one, jobs):
            print(f"done: {name}", file=sys.stderr)

    from arm_reach.io import read_csv
    base = read_csv(out / "baseline" / "stories.csv")
    print(f"seed {args.seed}, first {args.stories} stories; learning steps per story "
          "(episodes), cumulative, ratio to baseline")
    print(f"{'setting':<12} {'s_max':>6} {'d+':>6} {'d-':>6}  per story          cum     ratio")
    for name in ("baseline", *SETTINGS):
        rows = read_csv(out / name / "stories.csv")
        per = " ".join(f"{int(r['steps']):>7}({r['episodes']}{'' if r['solved'] == '1' else '!'})"
                       for r in rows)
        cum = int(rows[-1]["cum_steps"])
        s = SETTINGS.get(name, ("-", "-", "-"))
        print(f"{name:<12} {s[0]:>6} {s[1]:>6} {s[2]:>6}  {per}  {cum:>8} "
              f"{cum / int(base[-1]['cum_steps']):>6.2f}")
    print("(! = story ended unsolved at max_episodes)")


if __name__ == "__main__":
    main()
