"""Seconds for one evaluation (every training and test target, noise-free, at S_min), with
the steps on raw MuJoCo (`engine="batched"`, the default since session 18) and through
dm_control's Environment.step (`engine="reference"`), for a fresh agent of CONFIG. A fresh
agent reaches few targets, so nearly every episode runs to its time limit: the slowest case.

    MUJOCO_GL=disable python bench/eval_speed.py [--config paper-shallow]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import torch  # noqa: E402

from arm_reach.config import load_config  # noqa: E402
from arm_reach.env import target_layout  # noqa: E402
from arm_reach.training.evaluation import Evaluator  # noqa: E402
from arm_reach.training.run import build_learner  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--config", default="paper-shallow")
    args = p.parse_args()
    torch.set_num_threads(1)
    config = load_config(args.config)
    learner = build_learner(config)
    train, test = target_layout(learner.env.physics, config.layout)
    evaluator = Evaluator(config, {"train": train, "test": test})
    for engine in ("reference", "batched"):
        t = time.perf_counter()
        out = evaluator.run(learner.agent, engine=engine)
        print(f"{engine:9s}: {time.perf_counter() - t:6.2f} s for {len(evaluator.targets)} "
              f"episodes of at most {config.env.max_steps} steps (train success "
              f"{out['train_success']:.3f}, test {out['test_success']:.3f})")


if __name__ == "__main__":
    main()
