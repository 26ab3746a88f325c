"""Whether two run directories hold the same run: their stories.csv and episodes.csv compared
row by row over the stories both have finished, every column but the wall time. Also each
run's learning steps per second of wall time over those stories.

Use it to check that one path reproduces another: `arm-reach train paper` against the member
`simplification_seed0` of `arm-reach compare paper --lockstep` (which ran across sessions,
resumed at story boundaries), for example.

    python bench/same_run.py ~/runs/main_job ~/runs/paper_consecutive/simplification_seed0

Given two comparison folders, it compares the members both hold, one line each, and sums
their learning steps and wall time over the stories compared (the same work, where every
member is the same: two machines' speed on it):

    python bench/same_run.py ~/runs/paper_shallow_seeds0 docs/figures/paper_shallow_fixed_epyc/runs
"""

from __future__ import annotations

import argparse
from pathlib import Path

from arm_reach.io import read_csv

TIMING = {"wall_s"}  # the only column that may differ between two runs of one seed


def compare_runs(a: Path, b: Path) -> tuple[int, int, str | None]:
    """(stories compared, episodes compared, the first difference or None)."""
    sa, sb = read_csv(a / "stories.csv"), read_csv(b / "stories.csv")
    n = min(len(sa), len(sb))
    for ra, rb in zip(sa[:n], sb[:n]):
        for col in ra:
            if col not in TIMING and ra[col] != rb.get(col):
                return n, 0, (f"stories.csv, story {ra['story']}, column {col!r}: "
                              f"{ra[col]!r} against {rb.get(col)!r}")
    last = sa[n - 1]["story"] if n else None
    ea, eb = ([r for r in read_csv(d / "episodes.csv")
               if n and int(r["story"]) <= int(last)] for d in (a, b))
    if len(ea) != len(eb):
        return n, min(len(ea), len(eb)), (f"episodes.csv: {len(ea)} episodes against "
                                          f"{len(eb)} in stories 1-{last}")
    for i, (ra, rb) in enumerate(zip(ea, eb)):
        if ra != rb:
            col = next(c for c in ra if ra[c] != rb.get(c))
            return n, i, (f"episodes.csv, story {ra['story']}, episode {ra['episode']}, column "
                          f"{col!r}: {ra[col]!r} against {rb.get(col)!r}")
    return n, len(ea), None


def rate(d: Path, stories: int) -> tuple[int, float]:
    """(learning steps, wall seconds) over the first `stories` stories of run `d`."""
    rows = read_csv(d / "stories.csv")[:stories]
    return sum(int(r["steps"]) for r in rows), sum(float(r["wall_s"]) for r in rows)


def compare_members(a: Path, b: Path) -> None:
    """Every member folder that both comparison folders hold, compared; then the sums."""
    names = sorted(d.name for d in a.iterdir() if (d / "stories.csv").is_file()
                   and (b / d.name / "stories.csv").is_file())
    if not names:
        raise SystemExit(f"{a} and {b}: no member folder (with a stories.csv) in both")
    same = stories = 0
    walls, steps = [0.0, 0.0], [0, 0]
    for name in names:
        n, episodes, diff = compare_runs(a / name, b / name)
        print(f"{name}: {n} stories, {episodes} episodes: "
              + ("identical, but for the wall time" if diff is None else f"differs: {diff}"))
        stories += n
        same += diff is None
        for i, d in enumerate((a, b)):
            s, w = rate(d / name, n)
            steps[i] += s
            walls[i] += w
    print(f"{same} of {len(names)} members identical over {stories} member-stories")
    for d, s, w in zip((a, b), steps, walls):
        print(f"{d}: {s:,} learning steps in {w:,.0f} s of those stories' wall time "
              f"({w / 3600:.2f} h), {s / w:,.0f} learning steps/s per member" if w > 0
              else f"{d}: no wall time")
    if walls[1] > 0:
        print(f"wall time, the first against the second: {walls[0] / walls[1]:.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    args = ap.parse_args()
    if not (args.a / "stories.csv").is_file() and not (args.b / "stories.csv").is_file():
        compare_members(args.a, args.b)
        return
    n, episodes, diff = compare_runs(args.a, args.b)
    print(f"stories compared: {n} (the stories both runs finished); episodes: {episodes}")
    print("identical, but for the wall time" if diff is None else f"first difference: {diff}")
    for d in (args.a, args.b):
        steps, wall = rate(d, n)
        print(f"{d}: {steps:,} learning steps in {wall / 3600:.2f} h of stories, "
              f"{steps / wall:,.0f} steps/s" if wall > 0 else f"{d}: no wall time")


if __name__ == "__main__":
    main()
