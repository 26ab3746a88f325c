"""Learning steps per second: arm-reach's training loop against Stable-Baselines3's DDPG on
the same task (SB3 through the Gymnasium face ArmReach-v0), the same networks, batch 64, one
update per environment step, one torch thread each, in one run on one machine.

    MUJOCO_GL=disable python bench/speed.py [--steps 3000] [--hidden 400] [--hidden 400,400]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402
import torch  # noqa: E402


def arm_reach_rate(hidden: list[int], steps: int, compile_: bool, engine: str,
                   update: str = "auto") -> float:
    """One run's story loop on `engine` (batched: the default; reference: dm_control's step)."""
    from lockstep_speed import endless

    from arm_reach.config import load_config
    from arm_reach.training.batched import drive_batched
    from arm_reach.training.run import build_learner
    from arm_reach.training.stories import drive
    learner = build_learner(load_config("paper", [f"agent.hidden={hidden}",
                                                  "memory.capacity=100000",
                                                  f"agent.compile={str(compile_).lower()}",
                                                  f"agent.update={update}"]))
    learner.env.task.target_position = np.array([5.0, 0.0, 0.0])  # full 800-step episodes

    def run(n: int) -> int:
        if engine == "batched":
            return drive_batched([endless(n)], [learner], learner.agent.agent)[0]
        return drive(endless(n), learner)
    run(800)  # warm up (and compile)
    t = time.perf_counter()
    done = run(steps)
    return done / (time.perf_counter() - t)


def sb3_rate(hidden: list[int], steps: int) -> float:
    import gymnasium as gym
    from stable_baselines3 import DDPG

    import arm_reach.gym  # noqa: F401
    env = gym.make("ArmReach-v0", target=[0.1, 0.0, 0.0])
    # beyond reach, as above, so that every episode runs its 800 steps: the face refuses such a
    # target, so it is set past the check, in the face's private list of targets
    env.unwrapped._targets = np.array([[5.0, 0.0, 0.0]])
    model = DDPG("MlpPolicy", env, learning_starts=64, batch_size=64, train_freq=1,
                 gradient_steps=1, buffer_size=100000, seed=0, verbose=0,
                 policy_kwargs={"net_arch": hidden})
    model.learn(total_timesteps=800)  # warm up
    t = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--hidden", action="append", help="comma-separated widths (repeatable)")
    args = p.parse_args()
    torch.set_num_threads(1)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, torch {torch.__version__}, "
          f"1 torch thread, batch 64, one update per step, {args.steps} timed steps")
    print("arm-reach: the defaults (batched engine, agent.update=auto: native for one hidden "
          "layer, torch compiled otherwise); the reference engine (dm_control's step) with the "
          "defaults; the batched engine with the torch update, compiled and eager")
    print(f"{'hidden':<12} {'arm-reach':>10} {'reference':>10} {'torch':>7} {'eager':>7} "
          f"{'SB3 DDPG':>9} {'ratio':>6}   (learning steps/s; ratio: arm-reach / SB3)")
    for h in args.hidden or ["400", "400,400"]:
        hidden = [int(x) for x in h.split(",")]
        ours = arm_reach_rate(hidden, args.steps, True, "batched")
        ref = arm_reach_rate(hidden, args.steps, True, "reference")
        compiled = arm_reach_rate(hidden, args.steps, True, "batched", "torch")
        eager = arm_reach_rate(hidden, args.steps, False, "batched", "torch")
        theirs = sb3_rate(hidden, args.steps)
        print(f"{str(hidden):<12} {ours:>10.0f} {ref:>10.0f} {compiled:>7.0f} {eager:>7.0f} "
              f"{theirs:>9.0f} {ours / theirs:>6.2f}")


if __name__ == "__main__":
    main()
