"""Environment speed: agent steps per second through dm_control, and raw mj_step calls.

    MUJOCO_GL=disable python bench/env_speed.py [--arm arm_2dof] [--steps 20000]

One agent step = the task's hooks + 5 physics sub-steps (control period 0.01 s, timestep
0.002 s). The raw figure is mujoco.mj_step on the same model, no Python task around it.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import arm_reach  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--arm", default="arm_2dof")
    p.add_argument("--steps", type=int, default=20000)
    args = p.parse_args()

    env = arm_reach.make_env(args.arm, seed=0)
    env.task.target_position = np.array([10.0, 0.0, 0.0])  # unreachable: episodes run full
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (args.steps, env.action_spec().shape[0]))
    env.reset()
    t = time.perf_counter()
    for a in actions:
        if env.step(a).last():
            env.reset()
    dm = args.steps / (time.perf_counter() - t)

    model, data = env.physics.model.ptr, env.physics.data.ptr
    n_sub = round(0.01 / model.opt.timestep)
    t = time.perf_counter()
    for _ in range(args.steps * n_sub):
        mujoco.mj_step(model, data)
    raw = args.steps * n_sub / (time.perf_counter() - t)

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, mujoco {mujoco.__version__}")
    print(f"arm {args.arm}, {args.steps} agent steps ({n_sub} physics sub-steps each)")
    print(f"dm_control env.step : {dm:10.0f} agent steps/s  ({1e6 / dm:6.1f} us/step)")
    print(f"raw mujoco.mj_step  : {raw:10.0f} physics steps/s ({1e6 / raw:6.2f} us/step)")
    print(f"                     = {raw / n_sub:10.0f} agent steps/s equivalent")


if __name__ == "__main__":
    main()
