"""What the main memory R_M holds at the end of each story, rebuilt from a comparison's
episodes.csv: the paper's reading of its own result is that task simplification fills R_M with
transitions of "high learning value" (only episodes at the true size are stored there), while
the baseline stores every failed search. R_M is a ring of `memory.capacity` transitions; each
episode adds its steps, and a reached target adds one terminal transition.

Per condition and block of stories: transitions in R_M, the terminal (reached) transitions
among them, and the share of R_M's transitions that come from episodes that reached the target.

    python bench/memory_content.py runs/paper_consecutive [--block 10]
"""

from __future__ import annotations

import argparse
from collections import deque
from pathlib import Path

import numpy as np

from arm_reach.report import load_comparison
from arm_reach.training.rundir import load_run_config


def story_ends(run: dict, capacity: int, s_min: float) -> list[tuple[int, int, int]]:
    """(transitions, terminals, transitions of reaching episodes) in R_M after each story."""
    ring: deque[tuple[int, bool]] = deque()  # (steps, reached) per stored episode, oldest first
    held = terminals = good = 0
    out, story = [], None
    for e in run["episodes"]:
        if story is not None and e["story"] != story:
            out.append((held, terminals, good))
        story = e["story"]
        if float(e["target_size"]) > s_min + 1e-9:  # simplified episodes go to R_L only
            continue
        steps, ok = int(e["steps"]), e["success"] == "1"
        ring.append((steps, ok))
        held, terminals, good = held + steps, terminals + ok, good + steps * ok
        while held > capacity:  # the oldest transitions are overwritten, one at a time
            old, old_ok = ring[0]
            drop = min(old, held - capacity)
            held, good = held - drop, good - drop * old_ok
            if drop == old:
                ring.popleft()
                terminals -= old_ok  # a terminal is an episode's last transition
            else:
                ring[0] = (old - drop, old_ok)
    if story is not None:
        out.append((held, terminals, good))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("out", type=Path, help="a comparison folder (CONDITION_seedN runs)")
    p.add_argument("--block", type=int, default=10, help="stories per row (default 10)")
    args = p.parse_args()
    print("| condition | stories | runs | transitions in R_M | reached (terminal) transitions "
          "| share from episodes that reached |")
    print("| --- | --- | --- | --- | --- | --- |")
    try:
        comparison = load_comparison(args.out)
    except (OSError, ValueError) as e:
        raise SystemExit(str(e)) from None
    for cond, runs in sorted(comparison.items()):
        ends = []
        for r in runs:
            config = load_run_config(r["dir"])
            ends.append(story_ends(r, config.memory.capacity, config.curriculum.s_min))
        n = max(len(e) for e in ends)
        for start in range(0, n, args.block):
            # each run's state at the last story of the block it reached
            last = [e[min(start + args.block, len(e)) - 1] for e in ends if len(e) > start]
            held, term, good = (np.array(v, float) for v in zip(*last))
            print(f"| {cond} | {start + 1}-{min(start + args.block, n)} | {len(last)} "
                  f"| {held.mean():,.0f} | {term.mean():,.0f} | {np.mean(good / held):.3f} |")


if __name__ == "__main__":
    main()
