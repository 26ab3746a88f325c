"""How many subnormal floats (nonzero, below 1.2e-38 in magnitude) an agent's tensors hold:
per network and Adam moment, over all layers, for each agent or story checkpoint given
(docs/PERFORMANCE.md, session 6: they cost the C update a microcode assist each until it
flushed them).

    python bench/subnormals.py RUN/checkpoints/story_0011.pt [MORE.pt ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("files", type=Path, nargs="+", help="agent.pt or checkpoints/story_NNNN.pt")
    args = p.parse_args()
    tiny = np.finfo(np.float32).tiny
    for path in args.files:
        state = torch.load(path, map_location="cpu", weights_only=False)["agent"]
        print(path)
        for name, value in state.items():
            parts = value.items() if isinstance(value, dict) else [("", value)]
            for sub, tensors in parts:
                if not isinstance(tensors, list):
                    continue
                a = np.concatenate([t.float().numpy().ravel() for t in tensors])
                n = int(((a != 0) & (np.abs(a) < tiny)).sum())
                print(f"  {(name + '/' + sub).rstrip('/'):22s} {n:6d} of {a.size:6d} subnormal "
                      f"({n / a.size:.1%})")


if __name__ == "__main__":
    main()
