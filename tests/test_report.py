"""The report's statistics, on a comparison folder written by hand: every figure in its table
can be worked out from the rows below."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from arm_reach.config import dump_config, load_config
from arm_reach.io import write_csv
from arm_reach.report import _standing, bootstrap_ci, median_run, ratio_ci, report

STORY = ["story", "target_index", "episodes", "steps", "cum_steps", "solved", "reliability",
         "train_success", "test_success", "wall_s"]


def write_run(folder, name, rows):
    """A run folder: its config, stories.csv from (steps, solved, reliability, train, test)
    per story (60 s each), and one episode per story."""
    run = folder / name
    run.mkdir(parents=True)
    condition = name.split("_seed")[0]
    seed = int(name.split("_seed")[1])
    (run / "config.yaml").write_text(dump_config(load_config(
        "smoke", [f"curriculum.condition={condition}", f"seed={seed}", "env.max_steps=1000"])))
    cum, stories, episodes = 0, [], []
    for k, (steps, solved, rel, train, test) in enumerate(rows, start=1):
        cum += steps
        stories.append({"story": k, "target_index": 0, "episodes": 1, "steps": steps,
                        "cum_steps": cum, "solved": solved, "reliability": rel,
                        "train_success": train, "test_success": test, "wall_s": 60})
        episodes.append({"story": k, "episode": 1, "target_size": 0.01, "success": solved,
                         "phase": "adapt"})
    write_csv(run / "stories.csv", STORY, stories)
    write_csv(run / "episodes.csv", ["story", "episode", "target_size", "success", "phase"],
              episodes)


@pytest.fixture
def comparison(tmp_path):
    out = tmp_path / "cmp"
    # the baseline: 100 + 100 steps to story 2 in both runs, nothing solved; seed 1 has a
    # third story, which the table (taken at story 2, the last every run reached) leaves out
    write_run(out, "baseline_seed0", [(100, 0, "", 0.25, 0.5), (100, 0, "", 0.25, 0.5)])
    write_run(out, "baseline_seed1", [(100, 0, "", 0.25, 0.5), (100, 0, "", 0.25, 0.5),
                                      (500, 1, 0.1, 0.9, 0.9)])
    # simplification: half the steps, story 1 solved with reliability 0.8 in both runs
    write_run(out, "simplification_seed0", [(50, 1, 0.8, 0.5, 0.25), (50, 0, "", 0.5, 0.25)])
    write_run(out, "simplification_seed1", [(50, 1, 0.8, 0.5, 0.75), (50, 0, "", 0.5, 0.75)])
    return out


def test_a_story_for_figure_4_that_no_drawn_run_has_is_refused_before_any_figure(comparison):
    for kwargs, needle in [({"story_for_fig4": 3}, "story_for_fig4: 3, but the runs Figure 4 "
                            "draws (each condition's lowest seed) have finished stories 1 to 2"),
                           ({"story_for_fig4": 0}, "story_for_fig4: an integer >= 1, got 0"),
                           ({"seed": -1}, "seed: an integer >= 0, got -1"),
                           ({"seed": 1.5}, "seed: an integer >= 0, got float 1.5")]:
        with pytest.raises((TypeError, ValueError), match=re.escape(needle)):
            report(comparison, **kwargs)
    assert not list(comparison.glob("*.png")) and not (comparison / "results.md").exists()
    path = comparison / "baseline_seed0" / "stories.csv"
    good = path.read_text()
    path.write_text(good.replace("\n1,0,1,100,", "\n1,0,1,,"))  # damage is said first
    with pytest.raises(ValueError, match="baseline_seed0/stories.csv: line 2, column 'steps'"):
        report(comparison, story_for_fig4=3)
    path.write_text(good)
    report(comparison, story_for_fig4=2, seed=np.int64(3))
    assert len(list(comparison.glob("*.png"))) == 6


def test_the_table_is_taken_at_the_last_story_every_run_reached(comparison, tmp_path):
    text = report(comparison, figures=tmp_path / "fig").read_text()
    # condition, runs (done), story, cumulative steps, train, test, unsolved, reliability,
    # wall time per run (all its stories, so the baseline's runs took 2 and 3 minutes)
    assert ("| baseline | 2 (0) | 2 | 200 [200, 200] | 0.25 [0.25, 0.25] | 0.50 [0.50, 0.50] "
            "| 2.0 [2.0, 2.0] | - | 2.5 [2.0, 3.0] |") in text
    assert ("| simplification | 2 (0) | 2 | 100 [100, 100] | 0.50 [0.50, 0.50] "
            "| 0.50 [0.25, 0.75] | 1.0 [1.0, 1.0] | 0.80 [0.80, 0.80] | 2.0 [2.0, 2.0] |") in text
    assert "simplification / baseline: **0.50** [0.50, 0.50]" in text
    # per story: story 3 only the baseline's seed 1 reached
    assert "| 1 | 0/2, 100, - | 2/2, 50, 0.80 |" in text
    assert "| 3 | 1/1, 500, 0.10 | - |" in text
    assert "`baseline_seed1` 3" in text and "`simplification_seed0` 2" in text
    import matplotlib.colors
    import matplotlib.image

    from arm_reach.report import COLORS
    for n in range(4, 10):
        (png,) = (tmp_path / "fig").glob(f"figure{n}_*.png")
        rgb = matplotlib.image.imread(png)[..., :3]
        for condition, color in COLORS.items():  # each condition's line drawn in its colour
            near = np.abs(rgb - matplotlib.colors.to_rgb(color)).max(axis=-1) < 0.02
            assert near.sum() > 20, (png.name, condition)  # (a marker or more)


def test_a_report_replaces_its_own_results_md_only(comparison, tmp_path):
    """An earlier report is replaced; notes of the user's at that name are kept, and nothing
    is drawn; figures into a run directory are refused before any is drawn."""
    first = report(comparison, figures=tmp_path / "fig").read_text()
    assert report(comparison, figures=tmp_path / "fig").read_text() == first
    (comparison / "results.md").write_text("my notes on these runs\n")
    with pytest.raises(ValueError, match=re.escape(
            f"results.md: {comparison / 'results.md'} is not a report (it does not begin "
            "'# Comparison'); writing would replace it")):
        report(comparison, figures=tmp_path / "fig2")
    assert (comparison / "results.md").read_text() == "my notes on these runs\n"
    assert not (tmp_path / "fig2").exists()
    (comparison / "results.md").unlink()
    run = comparison / "baseline_seed0"
    with pytest.raises(ValueError, match=f"--figures: {re.escape(str(run))} is a run directory"):
        report(comparison, figures=run)
    for inside in (run / "checkpoints", run / "figs" / "deeper"):  # at any depth
        with pytest.raises(ValueError) as e:
            report(comparison, figures=inside)
        assert str(e.value) == (f"--figures: {inside} lies in the run directory {run.resolve()}; "
                                "the figures would lie among its files: give another folder")
    member = comparison / "baseline_seed9"  # a new folder, which compare would read as a run
    with pytest.raises(ValueError, match=re.escape(f"--figures: {member} is named as a member")):
        report(comparison, figures=member)
    assert not list(run.rglob("*.png")) and not member.exists()
    assert not (run / "figs").exists() and not (comparison / "results.md").exists()


@pytest.mark.parametrize("changes", [{"cum_steps": 0}, {"cum_steps": 250},
                                     {"steps": 0, "cum_steps": 100}])  # (a sum still right)
def test_rows_whose_steps_do_not_add_up_are_refused(comparison, changes):
    """No run writes them (its cum_steps are its steps summed, and an episode is at least one
    step); a ratio over them would be inf or wrong, so the file is called damaged."""
    from arm_reach.io import read_csv
    path = comparison / "baseline_seed0" / "stories.csv"
    rows = read_csv(path)
    rows[1].update(changes)
    write_csv(path, list(rows[0]), rows)
    with pytest.raises(ValueError, match=re.escape(f"{path}: story 2 has ")):
        report(comparison)
    assert not (comparison / "results.md").exists()


@pytest.mark.parametrize("key, value, allowed", [
    ("solved", 7, "0 or 1"), ("reliability", -5, "from 0 to 1, or empty"),
    ("train_success", 7.5, "from 0 to 1, or empty"), ("test_success", -1, "from 0 to 1, or empty"),
    ("wall_s", -99999, "a time in seconds, 0 or more"),
    ("steps", 1001, "at most episodes x env.max_steps (1 x 1000)")])
def test_values_no_run_writes_are_refused(comparison, key, value, allowed):
    """A success above 1, a negative time, more steps than the episodes can hold: the table's
    intervals and the export's median would be computed from them, so the file is damaged."""
    from arm_reach.io import read_csv
    path = comparison / "baseline_seed0" / "stories.csv"
    rows = read_csv(path)
    rows[1][key] = value
    if key == "steps":
        rows[1]["cum_steps"] = int(rows[0]["steps"]) + value
    write_csv(path, list(rows[0]), rows)
    with pytest.raises(ValueError) as e:
        report(comparison)
    assert str(e.value) == (f"{path}: story 2 has {key} {value}, where a run of its config "
                            f"writes {allowed}: the file is damaged")
    assert not (comparison / "results.md").exists()


def test_the_caps_bound_only_an_unsolved_story(tmp_path):
    """An unsolved story ends at its first episode past a cap: below story.max_steps +
    env.max_steps steps, at most story.max_episodes episodes. A solved one runs its fine-tune
    episodes past the cap."""
    from arm_reach.report import _check_values
    config = load_config("smoke", ["story.max_steps=500", "env.max_steps=100"])  # 12 episodes

    def row(solved, steps, episodes):
        return {"solved": str(solved), "steps": str(steps), "episodes": str(episodes),
                "wall_s": "1.5", "reliability": "", "train_success": "", "test_success": ""}

    for ok in (row(0, 599, 6), row(0, 550, 12), row(1, 1300, 13)):
        _check_values(tmp_path, 1, ok, config)
    for bad, key, allowed in ((row(0, 600, 6), "steps", "below story.max_steps + env.max_steps "
                               "(500 + 100) unsolved"),
                              (row(0, 1300, 13), "episodes", "at most story.max_episodes (12) "
                               "unsolved")):
        with pytest.raises(ValueError) as e:
            _check_values(tmp_path, 1, bad, config)
        assert str(e.value) == (f"{tmp_path}/stories.csv: story 1 has {key} {bad[key]}, where a "
                                f"run of its config writes {allowed}: the file is damaged")


def test_median_run_is_the_lower_middle_by_test_success(comparison):
    from arm_reach.report import load_runs
    runs = load_runs(comparison)
    assert median_run(runs["simplification"], 2)["seed"] == 0  # 0.25 and 0.75: the lower
    assert median_run(runs["baseline"], 3)["seed"] == 1  # the only run with a story 3
    assert median_run(runs["baseline"][:1], 3) is None  # seed 0 did not reach it


def test_bootstrap_and_ratio_intervals():
    rng = np.random.default_rng(0)
    assert bootstrap_ci(np.full(5, 3.0), rng) == (3.0, 3.0)
    assert bootstrap_ci(np.array([7.0]), rng) == (7.0, 7.0)
    assert bootstrap_ci(np.array([1.0, np.nan]), rng) == (1.0, 1.0)  # NaN dropped
    assert all(math.isnan(x) for x in bootstrap_ci(np.array([np.nan]), rng))
    lo, hi = bootstrap_ci(np.arange(100.0), rng)
    assert lo < 49.5 < hi and hi - lo < 30  # about +-1.96 * 29 / 10
    a, b = np.array([1.0, 2.0, 3.0]), np.array([4.0, 4.0, 4.0])
    r, lo, hi = ratio_ci(a, b, rng)
    assert r == 0.5 and 0.25 <= lo < 0.5 < hi <= 0.75  # resampled means lie in [1, 3] / 4


def test_median_run_is_the_lower_middle_by_test_success_and_ties_go_by_seed():
    def run(seed, tests, done=False):
        return {"seed": seed, "dir": Path(f"simplification_seed{seed}"), "done": done,
                "stories": [{"test_success": str(t)} for t in tests]}

    runs = [run(0, [0.1, 0.5]), run(1, [0.9, 0.2]), run(2, [0.0, 0.2]), run(3, [0.3, 0.9], True)]
    assert median_run(runs, 2)["seed"] == 2  # 0.2 (seed 1), 0.2 (seed 2), 0.5, 0.9
    assert median_run(runs, 1)["seed"] == 0  # 0.0, 0.1, 0.3, 0.9: the lower middle is 0.1
    assert median_run(runs[:3], 2)["seed"] == 2  # 0.2 (seed 1), 0.2 (seed 2), 0.5
    runs.append(run(4, [0.4]))  # a run that has finished one story only
    text = "\n".join(_standing({"simplification": runs}, 1))
    assert ("`simplification_seed3` 2 done, `simplification_seed4` 1." in text
            and "at story 1: simplification `simplification_seed3` (0.30)" in text)


def test_median_run_leaves_out_runs_not_evaluated_at_that_story():
    runs = [{"seed": s, "dir": Path(f"baseline_seed{s}"), "done": False,
             "stories": [{"test_success": t}]} for s, t in ((0, ""), (1, "0.5"), (2, "0.1"))]
    assert median_run(runs, 1)["seed"] == 2  # of 0.1 and 0.5, the lower middle
    assert median_run(runs[:1], 1) is None
    assert "baseline: no test success at this story" in "\n".join(_standing(
        {"baseline": runs[:1]}, 1))
