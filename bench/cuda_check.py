"""The `--device cuda` check, prepared for a GPU machine: one short script that trains a smoke
run on the GPU, checks one update against the CPU's, and times the update of 1 and 12 members,
eager and compiled, on both devices.

    MUJOCO_GL=disable python bench/cuda_check.py [--out runs/cuda_check]

Exits 1 with a message when this torch has no CUDA device.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from arm_reach.agents import DDPG  # noqa: E402
from arm_reach.config import load_config  # noqa: E402
from arm_reach.memory import Batch  # noqa: E402
from arm_reach.training.run import train  # noqa: E402


def batch(members: int, n: int = 64, obs: int = 9, act: int = 2) -> Batch:
    r = np.random.default_rng(0)
    f = np.float32
    return Batch(r.normal(size=(members, n, obs)).astype(f),
                 r.uniform(-1, 1, (members, n, act)).astype(f),
                 r.normal(size=(members, n)).astype(f), r.normal(size=(members, n, obs)).astype(f),
                 np.zeros((members, n), f))


def update_ms(device: str, members: int, compile_: bool, n: int = 300) -> float:
    cfg = load_config("paper", [f"agent.device={device}",
                                f"agent.compile={str(compile_).lower()}"]).agent
    agent, b = DDPG(9, 2, cfg, seed=list(range(members))), batch(members)
    for _ in range(20):
        agent.update(b)
    if device == "cuda":
        torch.cuda.synchronize()
    t = time.perf_counter()
    for _ in range(n):
        agent.update(b)  # returns host arrays: each update ends synchronised
    return (time.perf_counter() - t) / n * 1e3


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--out", default=None, help="folder for the smoke run (default: a temp dir)")
    args = p.parse_args()
    if not torch.cuda.is_available():
        print(f"no CUDA device visible to torch {torch.__version__}", file=sys.stderr)
        return 1
    torch.set_num_threads(1)
    print(f"torch {torch.__version__}, {torch.cuda.get_device_name()}")
    out = Path(args.out or tempfile.mkdtemp()) / "smoke_cuda"
    t = time.perf_counter()
    train(load_config("smoke", ["agent.device=cuda"]), out)
    print(f"smoke run on cuda: {out} ({time.perf_counter() - t:.1f} s)")

    ref = {}
    for device in ("cpu", "cuda"):
        cfg = load_config("paper", [f"agent.device={device}", "agent.compile=false"]).agent
        ref[device] = DDPG(9, 2, cfg, seed=[0, 1]).update(batch(2))
    err = max(np.max(np.abs(ref["cuda"][k] - ref["cpu"][k]) / (np.abs(ref["cpu"][k]) + 1e-6))
              for k in range(2))
    print(f"one update, cuda against cpu: largest relative loss difference {err:.2e}")

    print(f"{'device':<6} {'members':>7} {'compile':>8} {'update ms':>10} {'per member us':>14}")
    for device in ("cpu", "cuda"):
        for members in (1, 12):
            for compile_ in (False, True):
                ms = update_ms(device, members, compile_)
                print(f"{device:<6} {members:>7} {str(compile_).lower():>8} {ms:>10.3f} "
                      f"{ms / members * 1e3:>14.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
