"""The paper's Figures 4 to 7, reliability and stories solved per story (Figures 8 and 9),
and a results table from a comparison's run directories.

Every curve is the mean over seeds with a 95 % bootstrap interval (resampling seeds).
"""

from __future__ import annotations

import math
import numbers
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from arm_reach.io import EPISODE_COLUMNS as RUN_EPISODES
from arm_reach.io import STORY_COLUMNS as RUN_STORIES
from arm_reach.io import atomic_write_text, check_out, is_run_dir, read_csv, user_path
from arm_reach.training.rundir import MEMBER_NAME, check_name, run_name

FIGURES = ("figure4_target_size.png", "figure5_train_success.png", "figure6_test_success.png",
           "figure7_cum_steps.png", "figure8_reliability.png", "figure9_solved.png")
COLORS = {"baseline": "tab:gray", "simplification": "tab:blue"}
RESAMPLES = 2000  # of the seeds, for every bootstrap interval


# the columns the report reads (a run of an earlier version may have had fewer of the others)
STORY_COLUMNS = {c: RUN_STORIES[c] for c in (
    "story", "episodes", "steps", "cum_steps", "solved", "reliability", "train_success",
    "test_success", "wall_s")}
EPISODE_COLUMNS = {c: RUN_EPISODES[c] for c in (
    "story", "episode", "target_size", "success", "phase")}


def _table(path: Path, columns: dict[str, str]) -> list[dict]:
    """A run's CSV, checked: it is there, has every column the report reads, and holds numbers
    where numbers belong; each fault is one error naming the file (and the line)."""
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing, so the run folder is damaged; move the run "
                                "aside, or rerun it")
    return read_csv(path, kinds=columns)


def _load_run(d: Path) -> dict:
    """A run's logs, checked (`_table`); a run inside its first story has no episodes yet."""
    # agent.pt is written last: seen before the CSVs are read, it means they are whole
    if (d / "agent.pt").is_dir():
        raise ValueError(f"{d / 'agent.pt'}: a folder, where the run's final agent belongs; the "
                         "run folder is damaged")
    done = (d / "agent.pt").is_file()
    stories = _table(d / "stories.csv", STORY_COLUMNS)
    episodes = _table(d / "episodes.csv", EPISODE_COLUMNS) if stories or done else []
    return {"dir": d, "stories": stories, "episodes": episodes, "done": done}


def check_run(d: Path, config) -> None:
    """A run folder's logs, checked as the report checks them (`_table`, `_check_rows`): one
    error naming the file if they are damaged, or fall short of a finished run's stories.
    `config` is the run's (its config.yaml, read already)."""
    _check_rows(_load_run(Path(d)), config)


def comparison_dir(path: str | Path) -> Path:
    """`path`, refused unless it is a folder."""
    out = Path(path)
    if not out.is_dir():
        raise FileNotFoundError(f"{out}: {'a file' if out.exists() else 'no such folder'}; give "
                                "a comparison folder (the --out of `arm-reach compare`)")
    return out


def load_runs(out: Path) -> dict[str, list[dict]]:
    """condition -> [{"seed", "dir", "stories", "episodes", "done"}] for each run in out/."""
    runs: dict[str, list[dict]] = defaultdict(list)
    for d in sorted(comparison_dir(out).iterdir()):
        m = MEMBER_NAME.match(d.name)
        if not m:
            continue
        # stories.csv is written at a story's end before checkpoint.pt and agent.pt: only a
        # run inside its first story has no rows, and it is left out
        after = next((n for n in ("agent.pt", "checkpoint.pt") if (d / n).exists()), None)
        run = _load_run(d) if (d / "stories.csv").is_file() or after else None
        if run and (run["stories"] or run["done"]):  # (a finished run with none: below)
            runs[m["condition"]].append({"seed": int(m["seed"]), **run})
        elif after:
            raise ValueError(f"{d}/stories.csv: no story, but {after} is written only after "
                             "one; the run folder is damaged: move it out, or rerun it")
    if not runs:
        if (Path(out) / "config.yaml").is_file():
            raise FileNotFoundError(f"{out}: one run directory, not a comparison folder; report "
                                    "reads the folder that compare wrote (its baseline_seedN "
                                    "and simplification_seedN)")
        raise FileNotFoundError(f"{out}: no run directories (baseline_seedN or "
                                "simplification_seedN, with stories.csv)")
    return dict(runs)


def _resampled_means(v: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The means of RESAMPLES resamples (with replacement) of `v`."""
    return v[rng.integers(0, len(v), (RESAMPLES, len(v)))].mean(1)


def bootstrap_ci(values: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
    """95 % percentile interval of the mean over RESAMPLES resamples of `values` (NaNs
    dropped)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return math.nan, math.nan
    if len(v) == 1:
        return float(v[0]), float(v[0])
    s = _resampled_means(v, rng)
    return float(np.percentile(s, 2.5)), float(np.percentile(s, 97.5))


def ratio_ci(a: np.ndarray, b: np.ndarray, rng: np.random.Generator
             ) -> tuple[float, float, float]:
    """mean(a) / mean(b) with a 95 % interval, resampling each group independently."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    r = _resampled_means(a, rng) / _resampled_means(b, rng)  # (a's drawn first, then b's)
    return float(a.mean() / b.mean()), float(np.percentile(r, 2.5)), float(np.percentile(r, 97.5))


def _column(runs: list[dict], col: str) -> np.ndarray:
    """(seeds, stories) of a stories.csv column; NaN where a run has no such story or value."""
    n = max(len(r["stories"]) for r in runs)
    m = np.full((len(runs), n), np.nan)
    for i, r in enumerate(runs):
        for j, row in enumerate(r["stories"]):
            try:
                m[i, j] = float(row.get(col))
            except (TypeError, ValueError):
                pass
    return m


def _plot_per_story(runs: dict, col: str, ylabel: str, title: str, path: Path,
                    rng: np.random.Generator, cumulative: bool = False) -> None:
    """Mean over seeds per story, with its interval; `cumulative`: of the column's running
    sum (a run's value stays NaN past its last story)."""
    import matplotlib.pyplot as plt

    from arm_reach.plots import save_figure
    fig, ax = plt.subplots(figsize=(6.4, 4))
    for cond, rs in sorted(runs.items()):
        m = _column(rs, col)
        if cumulative:
            m = np.where(np.isnan(m), np.nan, np.nancumsum(m, axis=1))
        x = np.arange(1, m.shape[1] + 1)
        mean = np.array([_nanmean(m[:, j]) for j in range(m.shape[1])])
        ci = np.array([bootstrap_ci(m[:, j], rng) for j in range(m.shape[1])])
        reached = [sum(len(r["stories"]) > j for r in rs) for j in range(m.shape[1])]
        n = (f"n={reached[0]}" if min(reached) == max(reached) else  # runs still going
             f"n={reached[0]}, {reached[-1]} by story {len(reached)}")
        ax.plot(x, mean, marker="o", ms=3, color=COLORS.get(cond), label=f"{cond} ({n})")
        ax.fill_between(x, ci[:, 0], ci[:, 1], color=COLORS.get(cond), alpha=0.2, lw=0)
    from matplotlib.ticker import MaxNLocator
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("story")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(frameon=False)
    save_figure(fig, path)


def _plot_reliability(runs: dict, path: Path, rng: np.random.Generator) -> None:
    """Per story: the share of runs that solved it, and the fine-tune success of those that
    did (each point says how many solved stories it averages)."""
    import matplotlib.pyplot as plt

    from arm_reach.plots import save_figure
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    for cond, rs in sorted(runs.items()):
        solved = _column(rs, "solved")
        rel = _column(rs, "reliability")
        x = np.arange(1, solved.shape[1] + 1)
        color = COLORS.get(cond)
        top.plot(x, [_nanmean(solved[:, j]) for j in range(len(x))], marker="o", ms=3,
                 color=color, label=cond)
        mean = np.array([_nanmean(rel[:, j]) for j in range(len(x))])
        ci = np.array([bootstrap_ci(rel[:, j], rng) for j in range(len(x))])
        bottom.plot(x, mean, marker="o", ms=3, color=color, label=cond)
        bottom.fill_between(x, ci[:, 0], ci[:, 1], color=color, alpha=0.2, lw=0)
        if len(x) <= 12:
            for xi, m, n in zip(x, mean, np.isfinite(rel).sum(0)):
                if np.isfinite(m):
                    bottom.annotate(f"{n}", (xi, m), textcoords="offset points", xytext=(4, 4),
                                    fontsize=7, color=color)
    top.set_ylabel("share of runs that\nsolved the story")
    top.set_ylim(-0.05, 1.05)
    top.set_title("Stories solved, and reliability of the solved ones")
    bottom.set_ylabel("fine-tune success\n(solved stories)")
    bottom.set_ylim(-0.05, 1.05)
    bottom.set_xlabel("story" + ("  (numbers: solved stories averaged)" if
                                 max(len(r["stories"]) for rs in runs.values() for r in rs) <= 12
                                 else ""))
    from matplotlib.ticker import MaxNLocator
    bottom.xaxis.set_major_locator(MaxNLocator(integer=True))
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    top.legend(frameon=False)
    save_figure(fig, path)


def _first_seed(rs: list[dict]) -> dict:
    """The run of a condition that Figure 4 draws: its lowest seed."""
    return min(rs, key=lambda r: r["seed"])


def _plot_target_size(runs: dict, story: int, path: Path) -> None:
    """Figure 4: the target size over the episodes of the run's `story`-th story (from 1),
    successes marked."""
    import matplotlib.pyplot as plt

    from arm_reach.plots import save_figure
    fig, ax = plt.subplots(figsize=(6.4, 4))
    for cond, rs in sorted(runs.items()):
        r = _first_seed(rs)
        if len(r["stories"]) < story:
            continue
        eps = [e for e in r["episodes"] if e["story"] == str(story)]
        if not eps:
            continue
        x = np.array([int(e["episode"]) for e in eps])
        size = np.array([float(e["target_size"]) for e in eps])
        ok = np.array([e["success"] == "1" for e in eps])
        ax.step(x, size, where="post", color=COLORS.get(cond), label=f"{cond} (seed {r['seed']})")
        ax.plot(x[ok], size[ok], "o", ms=3, color=COLORS.get(cond), mfc="none")
        fine = [int(e["episode"]) for e in eps if e["phase"] == "fine_tune"]
        if fine:
            ax.axvline(fine[0], color=COLORS.get(cond), ls=":", lw=1)
    ax.set_xlabel(f"episode of story {story}  (circles: success; dotted: fine-tune starts)")
    ax.set_ylabel("target radius T_S (m)")
    ax.set_title("Figure 4: target size adaptation")
    ax.grid(alpha=0.3)
    ax.legend(frameon=False)
    save_figure(fig, path)


def _nanmean(v: np.ndarray) -> float:
    return float(np.nanmean(v)) if np.isfinite(v).any() else math.nan


def _fmt_ci(mean: float, lo: float, hi: float, digits: int = 0) -> str:
    if not math.isfinite(mean):
        return "-"
    return f"{mean:,.{digits}f} [{lo:,.{digits}f}, {hi:,.{digits}f}]"


def _check_rows(run: dict, config) -> None:
    """A run's rows, checked against each other and its config: stories 1 to n in order,
    each with the episodes stories.csv counts for it, and every story if the run finished.
    Rows removed by hand would otherwise drop a story, or a whole condition, unseen."""
    d = run["dir"]
    numbers = [int(r["story"]) for r in run["stories"]]
    if numbers != list(range(1, len(numbers) + 1)):
        raise ValueError(f"{d}/stories.csv: its stories are not 1 to {len(numbers)} in order; "
                         "rows were removed or the file was edited: the file is damaged")
    total = config.stories
    if run["done"] and len(numbers) != total:
        raise ValueError(f"{d}/stories.csv: holds {len(numbers)} "
                         f"stor{'y' if len(numbers) == 1 else 'ies'}, but the run finished "
                         f"all {total} (it has agent.pt); rows were removed, or story.count "
                         "in its config.yaml was edited: the run is damaged")
    # (episodes.csv is written before stories.csv: a kill between them leaves the next
    # story's episodes there, which a resume drops)
    counts = Counter(int(e["story"]) for e in run["episodes"])
    cum = 0
    for r, n in zip(run["stories"], numbers):
        cum += int(r["steps"])
        if int(r["cum_steps"]) != cum or int(r["steps"]) < int(r["episodes"]):
            raise ValueError(f"{d}/stories.csv: story {n} has {r['steps']} steps in "
                             f"{r['episodes']} episodes and cum_steps {r['cum_steps']}, where "
                             f"its stories' steps sum to {cum} and each episode takes at least "
                             "one: the file is damaged")
        if counts[n] != int(r["episodes"]):
            raise ValueError(f"{d}/episodes.csv: holds {counts[n]} episodes of story {n}, but "
                             f"stories.csv counts {r['episodes']}; rows were removed "
                             "or the file was edited: the file is damaged")
        _check_values(d, n, r, config)


def _check_values(d: Path, n: int, r: dict, config) -> None:
    """Story `n`'s row `r`, refused where it holds a value no run of `config` writes."""
    story, longest = config.story, config.env.max_steps
    steps, episodes = int(r["steps"]), int(r["episodes"])
    limits = [("solved", r["solved"] in ("0", "1"), "0 or 1"),
              ("steps", steps <= episodes * longest,
               f"at most episodes x env.max_steps ({episodes:,} x {longest})"),
              ("wall_s", float(r["wall_s"]) >= 0, "a time in seconds, 0 or more")]  # (finite)
    limits += [(k, r[k] == "" or 0 <= float(r[k]) <= 1, "from 0 to 1, or empty")
               for k in ("reliability", "train_success", "test_success")]
    if r["solved"] == "0":  # an unsolved story ends at its first episode past a cap
        cap = story.max_steps
        limits += [("episodes", episodes <= story.max_episodes,
                    f"at most story.max_episodes ({story.max_episodes:,}) unsolved")]
        if cap is not None:
            limits += [("steps", steps < cap + longest, f"below story.max_steps + env.max_steps "
                        f"({cap:,} + {longest}) unsolved")]
    for key, ok, allowed in limits:
        if not ok:
            raise ValueError(f"{d}/stories.csv: story {n} has {key} {r[key]}, where a run of "
                             f"its config writes {allowed}: the file is damaged")


def check_runs(runs: dict):
    """Refuse runs that differ in more than their seed and condition: the report would set
    them side by side as one comparison; and runs whose rows do not add up (`_check_rows`).
    Returns the config they share (the first run's, seed and condition aside)."""
    from arm_reach.config import ConfigError, member_differences
    from arm_reach.training.rundir import load_run_config
    first = None
    for r in sorted((r for rs in runs.values() for r in rs), key=lambda r: r["dir"].name):
        config = load_run_config(r["dir"])  # a run folder without one is refused
        check_name(r["dir"], config)
        _check_rows(r, config)
        if first is None:
            first = (r["dir"].name, config)
            continue
        changed = member_differences(first[1], config)
        if changed:
            key, (a, b) = next(iter(changed.items()))
            raise ConfigError(f"{r['dir']}: run with another config than {first[0]} ({key}: "
                              f"{b!r} here, {a!r} there); a comparison folder holds the runs "
                              "of one config: move the others out")
    return first[1]


def _rules(story) -> str:
    """The story end rule and caps (a `StoryConfig`), as the report's first line says them."""
    return (f"end rule `{story.end_rule}`, cap {story.max_steps or 'none'} learning steps and "
            f"{story.max_episodes} episodes per story")


def median_run(runs: list[dict], story: int) -> dict | None:
    """The run with the median test success at `story` (the lower of the two middle ones for
    an even count; ties broken by seed): the representative agent of a condition. Runs not
    evaluated at that story, or that did not reach it, are left out; None if no run was."""
    scored = [(float(r["stories"][story - 1]["test_success"] or "nan"), r["seed"], i)
              for i, r in enumerate(runs) if len(r["stories"]) >= story]
    ranked = sorted(s for s in scored if math.isfinite(s[0]))
    return runs[ranked[(len(ranked) - 1) // 2][2]] if ranked else None


def _standing(runs: dict, n_st: int) -> list[str]:
    """How far each run got, and each condition's median run at story `n_st`."""
    lines = ["Stories finished per run (`done`: the run has finished every story): " + ", ".join(
        f"`{r['dir'].name}` {len(r['stories'])}{' done' if r['done'] else ''}"
        for c in sorted(runs) for r in sorted(runs[c], key=lambda r: r["seed"])) + ".", ""]
    medians = []
    for c in sorted(runs):
        m = median_run(runs[c], n_st)
        if m is None:
            medians.append(f"{c}: no test success at this story")
            continue
        medians.append(f"{c} `{m['dir'].name}` "
                       f"({float(m['stories'][n_st - 1]['test_success']):.2f})")
    lines += [f"Median run by test success at story {n_st}: " + "; ".join(medians) + ".", ""]
    return lines


def _per_story(runs: dict) -> list[str]:
    """Per story and condition: stories solved, learning steps, reliability."""
    conds = sorted(runs)
    head = "| story | " + " | ".join(f"{c}: solved, steps, reliability" for c in conds) + " |"
    lines = ["Per story (mean over the runs that reached it):", "", head,
             "| --- |" + " --- |" * len(conds)]
    for j in range(max(len(r["stories"]) for rs in runs.values() for r in rs)):
        cells = []
        for c in conds:
            rows = [r["stories"][j] for r in runs[c] if len(r["stories"]) > j]
            if not rows:
                cells.append("-")
                continue
            solved = sum(row["solved"] == "1" for row in rows)
            steps = np.mean([float(row["steps"]) for row in rows])
            rel = _nanmean(np.array([float(row["reliability"] or "nan") for row in rows]))
            cells.append(f"{solved}/{len(rows)}, {steps:,.0f}, "
                         f"{'-' if not math.isfinite(rel) else f'{rel:.2f}'}")
        lines.append(f"| {j + 1} | " + " | ".join(cells) + " |")
    return [*lines, ""]


HEADING = "# Comparison"  # results.md's first line: what `report` may replace


def check_results_md(out: Path) -> None:
    """Refuse, before any work, a results.md in `out` that `report` did not write: it would be
    replaced by the report."""
    path = Path(out) / "results.md"
    if path.is_file() and not _is_report(path):
        raise ValueError(f"results.md: {path} is not a report (it does not begin {HEADING!r}); "
                         "writing would replace it: move it, and run again")


def _is_report(path: Path) -> bool:
    """Whether `path` begins as a report `report` wrote (a file of the user's is kept)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            return f.readline().rstrip("\n") == HEADING
    except OSError:
        return False


def load_comparison(out: Path) -> dict:
    """`load_runs`, refused as the report refuses them (`check_runs`): damaged logs, or runs of
    two configs."""
    runs = load_runs(out)
    check_runs(runs)
    return runs


def _check_figures(out: Path, figures: Path) -> None:
    """Refuse a figures folder in a run directory, at any depth (its figures would lie among
    the run's files), or one in `out` named as a member (CONDITION_seedN), which `compare`,
    `export` and the report would read as a run."""
    where = figures.resolve()
    for folder in (where, *where.parents):
        if is_run_dir(folder):
            place = ("is a run directory" if folder == where
                     else f"lies in the run directory {folder}")
            raise ValueError(f"--figures: {figures} {place}; the figures would lie among its "
                             "files: give another folder")
    if where.parent == out.resolve() and run_name(where.name):
        raise ValueError(f"--figures: {figures} is named as a member of the comparison in {out} "
                         "(CONDITION_seedN), which would be read as a run: give another name")


def report(out: Path, figures: Path | None = None, story_for_fig4: int = 1,
           seed: int = 0) -> Path:
    """Draw the figures (`FIGURES`: the paper's 4 to 7, and 8 and 9) and write results.md in
    `out` (the figures in `figures` if given)."""
    for name, value, least in (("story_for_fig4", story_for_fig4, 1), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise TypeError(f"{name}: an integer >= {least}, got {type(value).__name__} "
                            f"{value!r}")
        if value < least:
            raise ValueError(f"{name}: an integer >= {least}, got {value!r}")
    out = user_path(out, "out")
    figures = user_path(figures, "figures") if figures else out
    if figures != out:
        _check_figures(out, figures)
    runs = load_runs(out)
    rules = _rules(check_runs(runs).story)  # every run's config read: a damaged one stops here
    # Figure 4 draws each condition's lowest seed: a story none of them reached draws nothing
    reached = max(len(_first_seed(rs)["stories"]) for rs in runs.values())
    if story_for_fig4 > reached:
        raise ValueError(f"story_for_fig4: {story_for_fig4}, but the runs Figure 4 draws (each "
                         f"condition's lowest seed) have finished stories 1 to {reached}; "
                         f"allowed is 1..{reached}")
    check_out(out / "results.md", "results.md")  # before any figure is replaced
    check_results_md(out)
    for name in FIGURES:
        check_out(figures / name, "--figures")
    rng = np.random.default_rng(seed)
    _plot_target_size(runs, story_for_fig4, figures / "figure4_target_size.png")
    _plot_per_story(runs, "train_success", "success on training targets",
                    "Figure 5: training-target success", figures / "figure5_train_success.png", rng)
    _plot_per_story(runs, "test_success", "success on test targets",
                    "Figure 6: test-target success", figures / "figure6_test_success.png", rng)
    _plot_per_story(runs, "cum_steps", "cumulative learning steps",
                    "Figure 7: cumulative learning steps", figures / "figure7_cum_steps.png", rng)
    _plot_reliability(runs, figures / "figure8_reliability.png", rng)
    _plot_per_story(runs, "solved", "stories solved so far", "Stories solved within the cap",
                    figures / "figure9_solved.png", rng, cumulative=True)

    lines = ["| condition | runs (done) | stories | cumulative learning steps at the last story "
             "| final train success | final test success | unsolved stories "
             "| reliability | wall time per run (min) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    last_cum = {}
    # every figure of the table is taken at the last story that every run has reached
    n_st = min(len(r["stories"]) for rs in runs.values() for r in rs)
    for cond, rs in sorted(runs.items()):
        cum = np.array([float(r["stories"][n_st - 1]["cum_steps"]) for r in rs])
        last_cum[cond] = cum
        tr = _column(rs, "train_success")[:, n_st - 1]
        te = _column(rs, "test_success")[:, n_st - 1]
        unsolved = np.array([sum(row["solved"] != "1" for row in r["stories"][:n_st])
                             for r in rs], float)
        wall = np.array([sum(float(row["wall_s"]) for row in r["stories"]) / 60 for r in rs])
        rel = np.array([_nanmean(v) for v in _column(rs, "reliability")[:, :n_st]])
        lines.append(
            f"| {cond} | {len(rs)} ({sum(r['done'] for r in rs)}) | {n_st} "
            f"| {_fmt_ci(cum.mean(), *bootstrap_ci(cum, rng))} "
            f"| {_fmt_ci(_nanmean(tr), *bootstrap_ci(tr, rng), 2)} "
            f"| {_fmt_ci(_nanmean(te), *bootstrap_ci(te, rng), 2)} "
            f"| {_fmt_ci(unsolved.mean(), *bootstrap_ci(unsolved, rng), 1)} "
            f"| {_fmt_ci(_nanmean(rel), *bootstrap_ci(rel, rng), 2)} "
            f"| {_fmt_ci(wall.mean(), *bootstrap_ci(wall, rng), 1)} |")
    text = [HEADING, "", f"Runs in `{out}`; {rules}. Mean over seeds with a 95 % "
            f"bootstrap interval ({RESAMPLES:,} resamples of the seeds), at story {n_st}, the "
            "last story that every run has finished. Unsolved stories count with the steps they "
            "ran to their cap; reliability is the success rate of a solved story's fine-tune "
            "episodes, averaged over the run's solved stories.", "", *lines, ""]
    if {"baseline", "simplification"} <= set(last_cum):
        r, lo, hi = ratio_ci(last_cum["simplification"], last_cum["baseline"], rng)
        text += [f"Cumulative learning steps, simplification / baseline: **{r:.2f}** "
                 f"[{lo:.2f}, {hi:.2f}] (the paper reports about 0.5).", ""]
    text += _standing(runs, n_st)
    text += _per_story(runs)
    text += ["Figures: `figure4_target_size.png`, `figure5_train_success.png`, "
             "`figure6_test_success.png`, `figure7_cum_steps.png`, `figure8_reliability.png`, "
             "`figure9_solved.png`.",
             ""]
    path = out / "results.md"
    atomic_write_text(path, "\n".join(text))
    return path
