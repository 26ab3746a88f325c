"""Each [400, 400] member's stories as they stand: learning steps and outcome per finished
story (`!` = unsolved at the cap), then the story running now from its progress.json (one
written in the last minute: a stopped run's is left from the story it lost), as one
markdown table; then, per condition, stories solved and the mean cumulative learning steps of
the members that finished all 3 stories.

    python docs/figures/quick_deep_epyc/stories_status.py [~/runs/quick_deep]
"""
import csv
import json
import os
import sys
import time

out = os.path.expanduser(sys.argv[1] if len(sys.argv) > 1 else "~/runs/quick_deep")
print("| member | story 1 | story 2 | story 3 | cumulative |")
print("| --- | --- | --- | --- | --- |")
done: dict[str, list[int]] = {}
solved: dict[str, list[int]] = {}
for cond in ("baseline", "simplification"):
    for seed in range(6):
        name = f"{cond}_seed{seed}"
        rows = list(csv.DictReader(open(f"{out}/{name}/stories.csv")))
        cells = [f"{int(r['steps']):,}{'' if r['solved'] == '1' else ' !'}" for r in rows]
        solved.setdefault(cond, []).extend(int(r["solved"]) for r in rows)
        progress = f"{out}/{name}/progress.json"
        if (len(rows) < 3 and os.path.exists(progress)
                and time.time() - os.path.getmtime(progress) < 60):
            p = json.load(open(progress))
            if p["in_progress"] and p["story"] == len(rows) + 1:
                cells.append(f"({p['story_steps']:,} so far)")
        cells += [""] * (3 - len(cells))
        cum = int(rows[-1]["cum_steps"]) if rows else 0
        if len(rows) == 3:
            done.setdefault(cond, []).append(cum)
        print(f"| {name} | {' | '.join(cells)} | {cum:,} after story {len(rows)} |")
print()
for cond in ("baseline", "simplification"):
    s, cums = solved.get(cond, []), done.get(cond, [])
    mean = f"{sum(cums) / len(cums):,.0f}" if cums else "-"
    print(f"{cond}: {sum(s)} of {len(s)} finished stories solved; {len(cums)} members finished "
          f"all 3, mean cumulative learning steps {mean}")
