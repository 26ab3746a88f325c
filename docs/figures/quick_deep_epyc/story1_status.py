"""For each [400, 400] member: story 1's outcome, or, for one still in it, about how many
learning steps it has run: the members of a lockstep group step together, so a member still in
story 1 has run as many steps as the group has, estimated from the group's first finisher's
rate (steps / wall_s of its story 1) times the time since the group started."""
import csv
import os
import sys
import time

out = os.path.expanduser("~/runs/quick_deep")
names = [f"{c}_seed{s}" for c in ("baseline", "simplification") for s in range(6)]
groups = {n: i % 2 for i, n in enumerate(names)}  # compare.deal, every member at the start
t0 = min(os.path.getmtime(f"{out}/{n}/config.yaml") for n in names)
now = time.time()
paused = float(sys.argv[1]) if len(sys.argv) > 1 else 0.0  # seconds the workers were stopped
rows, rate = {}, {}
for n in names:
    p = f"{out}/{n}/stories.csv"
    if os.path.exists(p):
        rows[n] = list(csv.DictReader(open(p)))
        r = rows[n][0]
        rate.setdefault(groups[n], []).append(int(r["steps"]) / float(r["wall_s"]))
print(f"{(now - t0) / 60:.0f} min since the start; group rates (steps/s a member, story 1):",
      {g: [round(x, 1) for x in v] for g, v in sorted(rate.items())})
for n in names:
    if n in rows:
        r = rows[n][0]
        outcome = "solved" if r["solved"] == "1" else "unsolved"
        print(f"{n:22s} story 1 {outcome}: {int(r['steps']):,} steps, "
              f"{r['episodes']} episodes, reliability {r['reliability'] or '-'}, "
              f"train {float(r['train_success']):.2f}, test {float(r['test_success']):.2f}")
    else:
        g = groups[n]
        est = min(rate[g]) * (now - t0 - paused) if g in rate else float("nan")
        print(f"{n:22s} story 1 in progress: about {est:,.0f} steps so far (group {g})")
