"""Does torch's pow give beta^t as the C library's powf does? For t = 1 .. 131,072 and the betas
of Adam, torch's eager pow and a compiled `beta ** t` (both vectorised over t) against powf
called through ctypes one t at a time (what the compiled update's loops called before
agents/adam.py's table, and what the table holds): how many t differ, in beta^t and in the
bias correction 1 - beta^t (docs/PERFORMANCE.md, session 16).

    MUJOCO_GL=disable python bench/pow_check.py
"""

from __future__ import annotations

import numpy as np
import torch

from arm_reach.agents.adam import BETAS, _powf


def main() -> None:
    torch.set_num_threads(1)
    powf = _powf()
    if powf is None:
        raise SystemExit("no C library powf to load here")
    t = torch.arange(1, (1 << 17) + 1, dtype=torch.float32)
    one = np.float32(1)
    for beta in BETAS:
        ref = np.array([powf(np.float32(beta), float(x)) for x in t.numpy()], np.float32)
        for name, f in (("eager pow", lambda x, b=beta: torch.pow(b, x)),
                        ("compiled beta ** t", torch.compile(lambda x, b=beta: b ** x))):
            got = f(t).numpy()
            d = np.flatnonzero(got.view(np.int32) != ref.view(np.int32)) + 1
            c = np.flatnonzero(one - got != one - ref) + 1
            print(f"beta {beta}, {name}: beta^t differs from powf at {len(d)} of {len(t)} t; "
                  f"1 - beta^t at {len(c)}: t = {c.tolist()}")


if __name__ == "__main__":
    main()
