"""Damaged files and folders handed to the commands: agent files and checkpoints, run folders
edited or cut short, output paths that would overwrite inputs, comparison folders with a bad
member. Each is one line naming the file (and the field), exit code 2, and nothing lost."""

import dataclasses
import json
import os
import re
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch
from conftest import assert_same_agent

from arm_reach.cli import main
from arm_reach.config import ConfigError, load_config
from arm_reach.io import atomic_write_text, read_csv, write_csv
from arm_reach.resources import data_dir
from arm_reach.training.run import train

AGENTS = data_dir("agents")


def _stop_after_first_story(row):
    if row["story"] == 1:
        raise KeyboardInterrupt


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A finished smoke run, and one stopped after story 1 of 2 (as if killed there)."""
    root = tmp_path_factory.mktemp("runs")
    finished = train(load_config("smoke"), root / "finished")
    with pytest.raises(KeyboardInterrupt):
        train(load_config("smoke"), root / "stopped", on_story=_stop_after_first_story)
    return finished, root / "stopped"


@pytest.fixture
def stopped(runs, tmp_path):
    return Path(shutil.copytree(runs[1], tmp_path / "stopped"))


@pytest.fixture
def finished(runs, tmp_path):
    return Path(shutil.copytree(runs[0], tmp_path / "finished"))


def run_cli(capsys, *argv) -> tuple[int, str]:
    capsys.readouterr()
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    return code, err


def one_line(err: str, *needles: str) -> None:
    assert len(err.splitlines()) == 1, err
    for n in needles:
        assert n in err, err


class _Evil:
    def __reduce__(self):
        return (os.system, (f"touch {self.mark}",))


def test_a_file_whose_loading_would_run_code_is_refused_and_runs_nothing(finished, tmp_path,
                                                                         capsys):
    evil = _Evil()
    evil.mark = tmp_path / "ran"
    torch.save({"format": "arm-reach-agent/1", "x": evil}, tmp_path / "evil.pt")
    code, err = run_cli(capsys, "evaluate", tmp_path / "evil.pt", "--out", tmp_path / "e.json")
    assert code == 2
    one_line(err, "evil.pt", "could run code")
    shutil.copy(tmp_path / "evil.pt", finished / "checkpoint.pt")
    (finished / "agent.pt").unlink()
    code, err = run_cli(capsys, "train", "--resume", finished, "-q")
    assert code == 2
    one_line(err, "checkpoint.pt", "could run code")
    assert not evil.mark.exists()
    assert not (tmp_path / "e.json").exists()


def test_bytes_damaged_in_a_torch_files_index_are_one_error_naming_it(tmp_path):
    """The zip index at a torch file's end, damaged at random: loaded, or one ValueError
    naming the file; never a bare UnicodeDecodeError, NotImplementedError or BadZipFile."""
    import random

    from arm_reach.io import load_torch
    good = (AGENTS / "arm_2dof_simplification.pt").read_bytes()
    rng = random.Random(1)
    kinds = set()
    for i in range(150):
        data = bytearray(good)
        for _ in range(rng.randint(1, 4)):
            data[len(data) - rng.randint(1, 1500)] = rng.randrange(256)
        path = tmp_path / f"d{i}.pt"
        path.write_bytes(bytes(data))
        try:
            load_torch(path, "an agent")
            kinds.add("loaded")
        except ValueError as e:
            assert str(e).startswith(f"{path}: not an agent") and "\n" not in str(e), str(e)
            kinds.add("refused")
    assert kinds == {"loaded", "refused"}  # (the damage reached both kinds of byte)


def _agent_with(tmp_path, name, **changes) -> Path:
    data = torch.load(AGENTS / "arm_2dof_simplification.pt", weights_only=True)
    for key, value in changes.items():
        data[key] = value(data) if callable(value) else value
    torch.save(data, tmp_path / name)
    return tmp_path / name


def _nan_actor(data):
    state = data["agent"]
    state["actor"] = [torch.full_like(w, float("nan")) for w in state["actor"]]
    return state


@pytest.mark.parametrize("name,changes,needles", [
    ("tensor_state.pt", {"agent": torch.zeros(3)}, ["the agent's state is a Tensor"]),
    ("obs_text.pt", {"obs_dim": "7"}, ["obs_dim is '7'", "from 1 to"]),
    ("obs_negative.pt", {"obs_dim": -1}, ["obs_dim is -1"]),
    ("obs_huge.pt", {"obs_dim": 10**12}, ["obs_dim is 1000000000000"]),
    ("nan_weights.pt", {"agent": _nan_actor}, ["network 'actor' holds non-finite weights"]),
    ("arm_moved.pt", {"config": lambda d: {**d["config"], "env": {
        **d["config"]["env"], "arm": "/nonexistent/arm.xml"}}},
     ["the agent's config", "env.arm", "/nonexistent/arm.xml"]),
    # values that only the arm can refuse: said as the agent file's too
    ("planar_elevations.pt", {"config": lambda d: {**d["config"], "layout": {
        **d["config"]["layout"], "train": {**d["config"]["layout"]["train"],
                                           "elevations_deg": [30.0]}}}},
     ["the agent's config: layout.train.elevations_deg: this arm is planar"]),
    ("s_min_huge.pt", {"config": lambda d: {**d["config"], "curriculum": {
        **d["config"]["curriculum"], "s_min": 0.5, "s_max": 0.5}}},
     ["the agent's config: curriculum.s_min: 0.5 m covers the whole workspace"]),
])
def test_a_damaged_agent_file_is_named_with_what_is_wrong(tmp_path, capsys, name, changes,
                                                          needles):
    """(`video` opens an agent the same way, `training.evaluate.open_agent`.)"""
    path = _agent_with(tmp_path, name, **changes)
    code, err = run_cli(capsys, "evaluate", path, "--out", tmp_path / "e.json")
    assert code == 2, err
    one_line(err, name, *needles)
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def _cut(path: Path, keep) -> None:
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(keep(lines)))


def _set_cell(path: Path, column: str, value: str) -> None:
    """Line 2's cell in `column` set to `value`."""
    def edit(lines):
        cells = lines[1].rstrip("\n").split(",")
        cells[lines[0].rstrip("\n").split(",").index(column)] = value
        return [lines[0], ",".join(cells) + "\n", *lines[2:]]
    _cut(path, edit)


@pytest.mark.parametrize("damage,needles", [
    (lambda r: _cut(r / "stories.csv", lambda lines: lines[:1]),
     ["stories.csv: holds 0 rows for stories 1-1", "checkpoint.pt was written after story 1"]),
    (lambda r: _cut(r / "episodes.csv", lambda lines: lines[:3]),
     ["episodes.csv: holds 2 episodes", "checkpoint.pt counts"]),
    (lambda r: _cut(r / "stories.csv", lambda lines: [lines[0].replace("cum_steps", "cumsteps"),
                                                      *lines[1:]]),
     ["stories.csv: the header has an unknown column 'cumsteps'"]),
    (lambda r: _set_cell(r / "stories.csv", "solved", "abc"),  # (metrics.json reads it)
     ["stories.csv: line 2, column 'solved': 'abc' is not a count (digits)"]),
    (lambda r: _set_cell(r / "episodes.csv", "cum_steps", "1e3"),
     ["episodes.csv: line 2, column 'cum_steps': '1e3' is not a count (digits)"]),
    (lambda r: (r / "config.yaml").write_text((r / "config.yaml").read_text().replace(
        "seed: 0", "seed: 3")),
     ["config.yaml differs from the config the run was trained with", "seed: 0 there, 3 here"]),
    (lambda r: (r / "config.yaml").write_text((r / "config.yaml").read_text().replace(
        "condition: simplification", "condition: baseline")),
     ["curriculum.condition: 'simplification' there, 'baseline' here"]),
])
def test_a_run_folder_edited_since_its_checkpoint_is_not_resumed(stopped, capsys, damage,
                                                                 needles):
    damage(stopped)
    before = {p.name: p.read_bytes() for p in stopped.iterdir() if p.is_file()}
    code, err = run_cli(capsys, "train", "--resume", stopped, "-q")
    assert code == 2, err
    one_line(err, *needles)
    assert {p.name: p.read_bytes() for p in stopped.iterdir() if p.is_file()} == before


def test_a_checkpoint_written_before_it_held_its_config_is_checked_against_the_story_file(
        stopped, capsys):
    """Checkpoints of runs begun before checkpoint.pt carried the config (the full protocol's):
    the config is read from the agent file of the checkpoint's story."""
    state = torch.load(stopped / "checkpoint.pt", weights_only=False)
    del state["config"]
    torch.save(state, stopped / "checkpoint.pt")
    cfg = stopped / "config.yaml"
    text = cfg.read_text()
    cfg.write_text(text.replace("seed: 0", "seed: 3"))
    code, err = run_cli(capsys, "train", "--resume", stopped, "-q")
    assert code == 2
    one_line(err, "checkpoints/story_0001.pt holds", "seed: 0 there, 3 here")
    cfg.write_text(text)  # put back, it resumes to the end
    assert run_cli(capsys, "train", "--resume", stopped, "-q")[0] == 0
    assert [r["story"] for r in read_csv(stopped / "stories.csv")] == ["1", "2"]


def test_a_folder_where_the_checkpoint_belongs_is_refused_before_any_story(stopped, capsys):
    (stopped / "checkpoint.pt").unlink()
    (stopped / "checkpoint.pt").mkdir()
    rows = (stopped / "stories.csv").read_text()
    code, err = run_cli(capsys, "train", "--resume", stopped, "-q")
    assert code == 2
    one_line(err, "checkpoint.pt: a folder, where a resume checkpoint belongs")
    assert (stopped / "stories.csv").read_text() == rows


@pytest.mark.parametrize("damage,needles", [
    (lambda r: (r / "agent.pt").write_bytes(b""), ["agent.pt: not an arm-reach agent"]),
    (lambda r: (r / "metrics.json").write_text('{"a":'), ["metrics.json: not valid JSON"]),
    (lambda r: (r / "metrics.json").write_text("[1, 2]"), ["metrics.json: holds a list"]),
    (lambda r: (r / "metrics.json").unlink(), ["metrics.json: missing"]),
    (lambda r: (r / "stories.csv").write_text(""), ["stories.csv: holds 0 stories, but the "
                                                    "run finished all 2"]),
    (lambda r: [(r / f).unlink() for f in ("stories.csv", "episodes.csv")],
     ["stories.csv: missing, so the run folder is damaged"]),
    # a config.yaml copied in from another run: the final agent is not that run's
    (lambda r: (r / "config.yaml").write_text((r / "config.yaml").read_text().replace(
        "gamma: 0.99", "gamma: 0.9")), ["agent.pt: not the agent of the run in", "agent.gamma"]),
])
def test_resuming_a_finished_run_checks_what_it_reports(finished, capsys, damage, needles):
    damage(finished)
    code, err = run_cli(capsys, "train", "--resume", finished, "-q")
    assert code == 2
    one_line(err, *needles)
    assert "run written" not in capsys.readouterr().out


def test_output_paths_that_would_overwrite_inputs_are_refused(finished, tmp_path, capsys):
    agent = finished / "agent.pt"
    kept = agent.read_bytes()
    loose = shutil.copy(agent, tmp_path / "loose.pt")
    named = shutil.copy(agent, tmp_path / "loose.json")  # an agent file in a JSON's name
    for source, out, needle in [(finished, agent, "is a file of the run directory"),
                                (finished, finished / "stories.csv", "a file of the run"),
                                (loose, loose, "must end in .json"),
                                (named, named, "is the file this command reads")]:
        code, err = run_cli(capsys, "evaluate", source, "--out", out)
        assert code == 2
        one_line(err, needle)
    assert agent.read_bytes() == kept == Path(loose).read_bytes() == Path(named).read_bytes()
    Path(loose).unlink()
    Path(named).unlink()
    for argv in (["evaluate", finished, "--out", f"{tmp_path}/newdir/"],
                 ["layout", "smoke", "--out", f"{tmp_path}/newdir/"]):
        code, err = run_cli(capsys, *argv)
        assert code == 2
        one_line(err, "ends in '/'")
    for name in ("v.png", "v.avi", "v"):
        code, err = run_cli(capsys, "video", finished, "--out", tmp_path / name, "--size", "64")
        assert code == 2
        one_line(err, "--out: the file's name must end in .mp4", repr(name))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["finished"]


@pytest.fixture(scope="module")
def seed1(tmp_path_factory):
    """A finished smoke run of seed 1, the second member of `comparison`."""
    return train(load_config("smoke", ["seed=1"]), tmp_path_factory.mktemp("seed1") / "run")


@pytest.fixture
def comparison(runs, seed1, tmp_path):
    out = tmp_path / "cmp"
    out.mkdir()
    shutil.copytree(runs[0], out / "simplification_seed0")
    shutil.copytree(seed1, out / "simplification_seed1")
    return out


def test_export_of_the_median_reads_members_not_folders_named_so(comparison, tmp_path, capsys):
    """A folder only named as a member (a figure put there, no config.yaml) is no unfinished
    run; a member's metrics.json cannot overwrite the export's record of where it came from."""
    (comparison / "simplification_seed7").mkdir()
    (comparison / "simplification_seed7" / "targets.png").write_bytes(b"a figure")
    metrics = comparison / "simplification_seed0" / "metrics.json"
    metrics.write_text(json.dumps({**json.loads(metrics.read_text()), "comparison": "evil",
                                   "member": "evil"}))
    code, err = run_cli(capsys, "export", comparison, "--condition", "simplification", "--out",
                        tmp_path / "a.pt")
    assert code == 0, err
    info = json.loads((tmp_path / "a.json").read_text())
    assert info["comparison"] == str(comparison) and info["member"].startswith("simplification")


def test_export_checks_every_path_it_writes_before_it_writes_one(comparison, tmp_path, capsys):
    (tmp_path / "x.pt").mkdir()
    (tmp_path / "y.json").mkdir()
    for out, needle in [(tmp_path / "x.pt", "is a directory"),
                        (tmp_path / "y.pt", "y.json is a directory"),
                        (comparison / "simplification_seed1" / "agent.pt", "a file of the run")]:
        code, err = run_cli(capsys, "export", comparison, "--condition", "simplification",
                            "--member", "simplification_seed0", "--out", out)
        assert code == 2
        one_line(err, needle)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cmp", "x.pt", "y.json"]


def test_export_refuses_a_damaged_metrics_json(comparison, tmp_path, capsys):
    """The export's JSON copies the run's metrics.json: a folder there, or a NaN (which the
    library never writes), is a damaged run, named, and nothing is written."""
    metrics = comparison / "simplification_seed0" / "metrics.json"
    kept = metrics.read_text()
    argv = ["export", comparison, "--condition", "simplification", "--member",
            "simplification_seed0", "--out", tmp_path / "a.pt"]
    metrics.write_text('{"stories": NaN}')
    code, err = run_cli(capsys, *argv)
    assert code == 2
    one_line(err, f"{metrics}: holds NaN, which arm-reach never writes (null stands for a "
             "missing number); the file is damaged")
    metrics.unlink()
    metrics.mkdir()
    code, err = run_cli(capsys, *argv)
    assert code == 2
    one_line(err, f"{metrics}: not a file (a folder?), where a JSON file belongs")
    assert not list(tmp_path.glob("a.*"))
    metrics.rmdir()
    metrics.write_text(kept)
    assert run_cli(capsys, *argv)[0] == 0


def test_export_replaces_an_earlier_export_but_no_file_of_the_users(comparison, tmp_path,
                                                                    capsys):
    """NAME.yaml and NAME.json are written beside --out NAME.pt: a config of the user's there,
    or a .pt that is not an export, is refused, and kept."""
    argv = ["export", comparison, "--condition", "simplification", "--member",
            "simplification_seed0", "--out"]
    (tmp_path / "mine.yaml").write_text("my config")
    (tmp_path / "old.pt").write_text("old agent")
    for out, mine in [(tmp_path / "mine.pt", tmp_path / "mine.yaml"),
                      (tmp_path / "old.pt", tmp_path / "old.pt")]:
        code, err = run_cli(capsys, *argv, out)
        assert code == 2
        one_line(err, f"--out: {mine} exists and is not part of an exported agent")
    assert (tmp_path / "mine.yaml").read_text() == "my config"
    assert (tmp_path / "old.pt").read_text() == "old agent"
    assert not list(tmp_path.glob("*.json"))
    assert run_cli(capsys, *argv, tmp_path / "new.pt")[0] == 0  # a new name, then over itself
    argv[argv.index("simplification_seed0")] = "simplification_seed1"
    assert run_cli(capsys, *argv, tmp_path / "new.pt")[0] == 0
    assert (tmp_path / "new.pt").read_bytes() == (
        comparison / "simplification_seed1" / "agent.pt").read_bytes()
    assert json.loads((tmp_path / "new.json").read_text())["member"] == "simplification_seed1"
    # an agent file of the user's with notes of the user's beside it, a YAML that is not its
    # config or a JSON that is no export's: kept; with its own config alone (as a shipped
    # agent written before exports named their source), replaced
    shutil.copy(comparison / "simplification_seed0" / "agent.pt", tmp_path / "copied.pt")
    for notes, text in (("copied.yaml", "my notes on it\n"), ("copied.json", '{"my": "notes"}')):
        if notes == "copied.json":
            shutil.copy(comparison / "simplification_seed0" / "config.yaml",
                        tmp_path / "copied.yaml")
        (tmp_path / notes).write_text(text)
        code, err = run_cli(capsys, *argv, tmp_path / "copied.pt")
        assert code == 2
        one_line(err, f"--out: {tmp_path / notes} exists and is not part of an exported")
        assert (tmp_path / notes).read_text() == text
    (tmp_path / "copied.json").unlink()
    assert run_cli(capsys, *argv, tmp_path / "copied.pt")[0] == 0


def test_an_export_cut_short_leaves_the_earlier_export_whole(comparison, tmp_path, capsys,
                                                             monkeypatch):
    """Ctrl-C while the third of export's files is written: none of the three is replaced,
    so the .pt, .yaml and .json never name two members."""
    from arm_reach import io as io_mod
    argv = ["export", comparison, "--condition", "simplification", "--out", tmp_path / "a.pt",
            "--member"]
    assert run_cli(capsys, *argv, "simplification_seed0")[0] == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    assert sorted(before) == ["a.json", "a.pt", "a.yaml"]
    real, calls = os.fsync, []

    def fsync(fd):
        calls.append(fd)
        if len(calls) == 3:
            raise KeyboardInterrupt
        real(fd)
    monkeypatch.setattr(io_mod.os, "fsync", fsync)
    code, _ = run_cli(capsys, *argv, "simplification_seed1")
    assert code == 130 and len(calls) == 3
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before


def test_an_export_of_runs_without_test_success_is_strict_json(comparison, tmp_path, capsys):
    """A run trained with evaluation.test off has no test success: null in AGENT.json (the
    NaN it once held is not JSON), and "-" where export prints it."""
    path = comparison / "simplification_seed1" / "stories.csv"
    rows = read_csv(path)
    for r in rows:
        r["test_success"] = ""
    write_csv(path, list(rows[0]), rows)
    capsys.readouterr()
    assert main(["export", str(comparison), "--condition", "simplification", "--member",
                 "simplification_seed0", "--out", str(tmp_path / "a.pt")]) == 0
    assert ", simplification_seed1 -\n" in capsys.readouterr().out
    text = (tmp_path / "a.json").read_text()
    info = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))
    assert info["final_test_success"]["simplification_seed1"] is None


def test_evaluate_refuses_an_agent_file_copied_into_a_run_from_another(runs, tmp_path,
                                                                       capsys):
    run = tmp_path / "run"
    shutil.copytree(runs[0], run)
    shutil.copy(AGENTS / "arm_6dof_simplification.pt", run / "agent.pt")
    for source in (run, run / "agent.pt"):
        code, err = run_cli(capsys, "evaluate", source, "--out", tmp_path / "e.json")
        assert code == 2
        one_line(err, "agent.pt: not the agent of the run", "env.arm: 'arm_6dof' there")
    assert not (tmp_path / "e.json").exists()


def test_an_agent_kept_beside_a_config_of_the_users_is_not_taken_for_a_run(tmp_path, capsys):
    """Only a run's folder (a finished story: stories.csv) is checked against its config."""
    folder = tmp_path / "project"
    folder.mkdir()
    shutil.copy(AGENTS / "arm_2dof_simplification.pt", folder / "agent.pt")
    (folder / "config.yaml").write_text("base: paper\nseed: 3\n")
    from arm_reach.agents import load_agent
    from arm_reach.training.evaluate import open_agent
    agent, config, _ = open_agent(folder / "agent.pt")  # no error: not a run
    assert config == load_agent(AGENTS / "arm_2dof_simplification.pt")[1]  # the file's own
    assert config.seed != 3 and (agent.obs_dim, agent.action_dim) == (7, 2)


def test_export_refuses_an_agent_file_of_another_run(comparison, runs, tmp_path, capsys):
    member = comparison / "simplification_seed0"
    shutil.copy(AGENTS / "arm_6dof_simplification.pt", member / "agent.pt")
    code, err = run_cli(capsys, "export", comparison, "--condition", "simplification",
                        "--member", "simplification_seed0", "--out", tmp_path / "a.pt")
    assert code == 2
    one_line(err, "agent.pt: not the agent of the run", "env.arm: 'arm_6dof' there")
    (member / "metrics.json").write_text("[1, 2]")
    shutil.copy(runs[0] / "agent.pt", member / "agent.pt")  # its own agent back
    code, err = run_cli(capsys, "export", comparison, "--condition", "simplification",
                        "--member", "simplification_seed0", "--out", tmp_path / "a.pt")
    assert code == 2
    one_line(err, "metrics.json: holds a list")
    assert not list(tmp_path.glob("a.*"))


def test_report_refuses_a_blank_number_before_it_replaces_a_figure(comparison, capsys):
    assert run_cli(capsys, "report", comparison)[0] == 0
    figures = {p: p.stat().st_mtime_ns for p in comparison.glob("*.png")}
    assert len(figures) == 6
    path = comparison / "simplification_seed1" / "stories.csv"
    rows = path.read_text().splitlines()
    cells = rows[1].split(",")
    cells[rows[0].split(",").index("steps")] = ""
    path.write_text("\n".join([rows[0], ",".join(cells), *rows[2:]]) + "\n")
    code, err = run_cli(capsys, "report", comparison)
    assert code == 2
    one_line(err, "simplification_seed1/stories.csv: line 2, column 'steps': '' is not a "
                  "count (digits)")
    assert {p: p.stat().st_mtime_ns for p in comparison.glob("*.png")} == figures


def test_a_csv_saved_with_a_byte_order_mark_reads_as_without(comparison, capsys):
    """Excel's "CSV UTF-8" puts a BOM before the header: the column 'story' is still there."""
    assert run_cli(capsys, "report", comparison)[0] == 0
    before = (comparison / "results.md").read_text()
    path = comparison / "simplification_seed1" / "stories.csv"
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    assert run_cli(capsys, "report", comparison)[0] == 0
    assert (comparison / "results.md").read_text() == before


def test_report_refuses_a_member_without_its_config(comparison, capsys):
    (comparison / "simplification_seed1" / "config.yaml").unlink()
    code, err = run_cli(capsys, "report", comparison)
    assert code == 2
    one_line(err, "simplification_seed1: not a run directory (no config.yaml)")


TINY = ["--set", "story.count=1", "--set", "story.max_episodes=4", "-q"]


@pytest.mark.parametrize("lockstep", [False, True])
def test_compare_refuses_a_bad_member_folder_before_it_trains_any(tmp_path, capsys, lockstep):
    out = tmp_path / "cmp"
    out.mkdir()
    (out / "simplification_seed0").write_text("mine")
    flags = ["--lockstep"] if lockstep else []
    code, err = run_cli(capsys, "compare", "smoke", "--seeds", "1", "--workers", "1",
                        "--out", out, *flags, *TINY)
    assert code == 2
    one_line(err, "simplification_seed0 exists and is a file")
    (out / "simplification_seed0").unlink()
    (out / "simplification_seed0").mkdir()
    (out / "simplification_seed0" / "config.yaml").write_text(
        (AGENTS / "arm_2dof_simplification.yaml").read_text())
    (out / "simplification_seed0" / "checkpoint.pt").write_bytes(b"")
    code, err = run_cli(capsys, "compare", "smoke", "--seeds", "1", "--workers", "1",
                        "--out", out, *flags, *TINY)
    assert code == 2
    one_line(err, "simplification_seed0/checkpoint.pt: not a torch file (damaged, empty or a "
             "folder)")
    assert sorted(p.name for p in out.iterdir()) == ["simplification_seed0"]


def test_a_lockstep_member_refused_at_its_start_leaves_no_folder_for_the_others(
        tmp_path, monkeypatch):
    """A member's refusal found only when the group starts (here, forced) removes the folders
    that the start made for the members before it."""
    from arm_reach.training import lockstep, run

    real = run.run_member

    def refuse_second(learner, run_dir, *args, **kwargs):
        if Path(run_dir).name == "b":  # as a damaged checkpoint is found: at the member's start
            def refused():
                raise ValueError("refused")
                yield
            return refused()
        return real(learner, run_dir, *args, **kwargs)
    monkeypatch.setattr(lockstep, "run_member", refuse_second)
    configs = [load_config("smoke", ["story.count=1", f"seed={s}"]) for s in (0, 1)]
    with pytest.raises(ValueError, match="refused"):
        lockstep.run_lockstep([(configs[0], tmp_path / "a", False),
                               (configs[1], tmp_path / "b", False)])
    assert list(tmp_path.iterdir()) == []


def test_a_write_error_names_the_file_written_not_its_temporary(tmp_path):
    (tmp_path / "results.md").mkdir()
    with pytest.raises(IsADirectoryError) as e:
        atomic_write_text(tmp_path / "results.md", "x")
    assert e.value.filename == str(tmp_path / "results.md")
    assert [p.name for p in tmp_path.iterdir()] == ["results.md"]


def test_a_full_disk_names_the_file_and_keeps_what_the_run_had(stopped, capsys, monkeypatch):
    """ENOSPC comes from write or fsync, with no file name in the error: the message names
    the file being written, says that a resume keeps the finished stories, and every file of
    the run is as it was (no temporary left beside them)."""
    import errno

    from arm_reach import io as io_mod

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")
    before = {p.relative_to(stopped): p.read_bytes() for p in stopped.rglob("*") if p.is_file()}
    monkeypatch.setattr(io_mod.os, "fsync", full)
    code, err = run_cli(capsys, "train", "--resume", stopped)
    assert code == 1
    one_line(err, f"error: {stopped}/", ": No space left on device; finished stories are kept, "
             "and the same command resumes the rest")
    after = {p.relative_to(stopped): p.read_bytes() for p in stopped.rglob("*") if p.is_file()}
    assert after == before


@pytest.mark.parametrize("what", ["bytes", "torch"])
def test_a_real_full_device_names_the_file_being_written(tmp_path, what):
    """/dev/full fails every write as a full disk does: a small file fails at the flush (and
    again at the close), a checkpoint inside torch.save; the error names the file either way."""
    import errno

    from arm_reach.io import _synced
    write = {"bytes": lambda f: f.write(b"a small file"),
             "torch": lambda f: torch.save({"w": torch.zeros(10_000)}, f)}[what]
    with pytest.raises(OSError) as e:
        _synced(Path("/dev/full"), tmp_path / "run" / "checkpoint.pt", write)
    assert e.value.errno == errno.ENOSPC
    assert e.value.filename == str(tmp_path / "run" / "checkpoint.pt")


def test_checkpoints_hold_the_config_they_were_trained_with(runs):
    from arm_reach.config import to_dict
    state = torch.load(runs[1] / "checkpoint.pt", weights_only=False)
    assert state["config"] == to_dict(load_config("smoke"))  # every key, as trained
    assert np.isfinite(state["wall_s"])


def test_an_existing_output_folder_needs_no_writable_parent(tmp_path, monkeypatch):
    """A resume, a report, a rerun compare write only inside their folder."""
    from arm_reach import io
    (tmp_path / "p" / "r").mkdir(parents=True)
    monkeypatch.setattr(io, "_writable", lambda folder: Path(folder) != tmp_path / "p")
    assert io.check_out(tmp_path / "p" / "r", "--out", folder=True) == tmp_path / "p" / "r"
    with pytest.raises(ValueError, match="p is not writable"):  # a new one is made in p
        io.check_out(tmp_path / "p" / "new", "--out", folder=True)
    with pytest.raises(ValueError, match="p is not writable"):  # as a file's temporary is
        io.check_out(tmp_path / "p" / "a.png", "--out")


def test_an_output_folder_where_no_file_can_be_made_is_refused_before_the_work(capsys):
    """Root may write anywhere by its permissions, but not in /proc: tried, not assumed."""
    code, err = run_cli(capsys, "layout", "smoke", "--out", "/proc/targets.png")
    assert code == 2
    one_line(err, "--out: /proc is not writable")


def test_a_lockstep_group_that_fails_stops_the_other_group(tmp_path, capsys):
    """One group refuses its member at the start; the other, hours of work in a real
    comparison, is stopped at once rather than left running to its end."""
    import multiprocessing as mp

    from arm_reach.compare import members
    from arm_reach.config import dump_config
    over = ["story.count=20", "story.max_episodes=50"]
    out = tmp_path / "cmp"
    bad = out / "baseline_seed0"
    bad.mkdir(parents=True)
    (bad / "config.yaml").write_text(dump_config(members("smoke", 1, ["baseline"], over)[0]
                                                 .config))
    shutil.copy(AGENTS / "arm_2dof_simplification.pt", bad / "checkpoint.pt")  # not a resume one
    flags = [a for o in over for a in ("--set", o)]
    code, err = run_cli(capsys, "compare", "smoke", "--seeds", "1", "--workers", "2",
                        "--lockstep", "--out", out, "-q", *flags)
    assert code == 2
    assert "checkpoint.pt: not a resume checkpoint" in err, err
    for child in mp.active_children():
        child.join(timeout=10)
    assert not mp.active_children()
    assert not (out / "simplification_seed0" / "agent.pt").exists()


def test_a_story_checkpoint_can_be_evaluated_again_but_not_written_over(stopped, capsys):
    story = stopped / "checkpoints" / "story_0001.pt"
    for _ in range(2):  # its default JSON beside it is not one of the run's own files
        code, err = run_cli(capsys, "evaluate", story)
        assert code == 0, err
    assert (stopped / "checkpoints" / "story_0001_evaluation.json").is_file()
    for out in (stopped / "checkpoints" / "story_0002.pt", stopped / "agent.pt"):
        code, err = run_cli(capsys, "evaluate", story, "--out", out)  # not there yet, still
        assert code == 2  # refused: one would make the unfinished run look finished
        one_line(err, f"is a file of the run directory {stopped.resolve()};")
    assert not (stopped / "agent.pt").exists()


def test_an_evaluation_replaces_an_earlier_one_but_no_other_file(finished, tmp_path, capsys):
    out = tmp_path / "e.json"
    for _ in range(2):
        code, err = run_cli(capsys, "evaluate", finished, "--out", out)
        assert code == 0, err
    earlier = out.read_text()
    export = shutil.copy(AGENTS / "arm_2dof_baseline.json", tmp_path / "exported.json")
    kept = Path(export).read_text()
    for other, text in [(Path(export), kept), (tmp_path / "notes.json", "not JSON\n"),
                        (tmp_path / "list.json", "[1, 2]\n"),
                        (tmp_path / "config.json", '{"base": "smoke", "agent": {"tau": 0.1}}\n')]:
        other.write_text(text)
        code, err = run_cli(capsys, "evaluate", finished, "--out", other)
        assert code == 2
        one_line(err, f"--out: {other} exists and is not an earlier evaluation")
        assert other.read_text() == text
    assert out.read_text() == earlier


def test_a_run_whose_mjcf_was_moved_resumes_with_arm_and_the_same_model_only(tmp_path, capsys,
                                                                             monkeypatch):
    """A run's config.yaml names its MJCF file (a run copied off a cluster: the file lies
    elsewhere now). A resume says where it was; `--arm` names where it is, accepted if it
    compiles to the model the checkpoint was trained on; nothing is changed if refused."""
    import yaml
    (tmp_path / "then").mkdir()
    shutil.copy(data_dir("assets") / "arm_2dof.xml", tmp_path / "then" / "arm.xml")
    config = load_config("smoke", [f"env.arm={tmp_path / 'then' / 'arm.xml'}", "story.count=3",
                                   "story.max_episodes=2"])
    done = []
    run = train(config, tmp_path / "run", on_story=done.append, stop=lambda: len(done) >= 2)
    assert len(read_csv(run / "stories.csv")) == 2 and not (run / "agent.pt").exists()
    (tmp_path / "then").rename(tmp_path / "now")  # moved, the run copied elsewhere
    now = tmp_path / "now" / "arm.xml"
    before = (run / "config.yaml").read_text()
    code, err = run_cli(capsys, "train", "--resume", run)
    assert code == 2
    one_line(err, f"{run / 'config.yaml'}: env.arm: MJCF file not found: "
             f"{tmp_path / 'then' / 'arm.xml'}; the run was trained on that file: put it, or "
             "a link to it, back at that path", "train --resume RUN --arm MJCF")
    edited = tmp_path / "edited.xml"
    edited.write_text(now.read_text().replace('kp="', 'kp="2', 1))
    member = Path(shutil.copytree(run, tmp_path / "cmp" / "simplification_seed0"))
    no_digest, other_mujoco, no_ckpt = (Path(shutil.copytree(run, tmp_path / n))
                                        for n in ("nd", "om", "nc"))
    for d, change in ((no_digest, lambda s: s.pop("model")),
                      (other_mujoco, lambda s: s["model"].update(mujoco="0.0.1"))):
        state = torch.load(d / "checkpoint.pt", weights_only=False)
        change(state)
        torch.save(state, d / "checkpoint.pt")
    (no_ckpt / "checkpoint.pt").unlink()
    for argv, needle in [
            (["--resume", run, "--arm", edited], f"--arm: {edited} is not the model the run was "
             "trained on (its compiled model differs"),
            (["--resume", run, "--arm", tmp_path / "none.xml"], "--arm: env.arm: MJCF file not "
             "found"),
            (["smoke", "--out", tmp_path / "new", "--arm", now], "--arm: only with --resume"),
            (["--resume", member, "--arm", now], "is named as a comparison's member"),
            (["--resume", no_digest, "--arm", now], "holds no digest of the model"),
            (["--resume", other_mujoco, "--arm", now], "was written under MuJoCo 0.0.1"),
            (["--resume", no_ckpt, "--arm", now], f"--arm: {no_ckpt} holds no checkpoint.pt "
             f"(no story finished), so nothing shows that {now} is the model it was trained "
             "on")]:
        code, err = run_cli(capsys, "train", *argv)
        assert code == 2
        one_line(err, needle)
    monkeypatch.chdir(member)  # a member is known by its folder's name, `.` too
    code, err = run_cli(capsys, "train", "--resume", ".", "--arm", now)
    assert code == 2
    one_line(err, "--arm: . is named as a comparison's member")
    monkeypatch.chdir(tmp_path)
    for d in (run, member, other_mujoco, no_digest, no_ckpt):
        assert (d / "config.yaml").read_text() == before and not (tmp_path / "new").exists()
    # in the library, another env.arm with no checkpoint to check it by is refused too
    with pytest.raises(ConfigError, match="differs from the config given to resume"):
        train(dataclasses.replace(config, env=dataclasses.replace(config.env, arm=str(now))),
              no_ckpt, resume=True)
    assert (no_ckpt / "config.yaml").read_text() == before
    # without a digest to check it by, a config.yaml edited by hand is refused as before
    (no_digest / "config.yaml").write_text(before.replace(str(tmp_path / "then"),
                                                          str(tmp_path / "now")))
    code, err = run_cli(capsys, "train", "--resume", no_digest)
    assert code == 2
    one_line(err, "differs from the config the run was trained with")
    code, err = run_cli(capsys, "train", "--resume", run, "--arm", now)
    assert code == 0, err
    assert len(read_csv(run / "stories.csv")) == 3 and (run / "agent.pt").is_file()
    moved = yaml.safe_load(before)
    moved["env"]["arm"] = str(now)
    assert yaml.safe_load((run / "config.yaml").read_text()) == moved  # only env.arm changed
    code, err = run_cli(capsys, "train", "--resume", run, "--arm", now)
    assert code == 2
    one_line(err, "is finished, so there is nothing to resume; `evaluate` and `video` take --arm")
    # the agent files written before the move name the old path: --arm for them too
    story = run / "checkpoints" / "story_0001.pt"
    code, err = run_cli(capsys, "evaluate", story, "--out", tmp_path / "e.json")
    assert code == 2
    one_line(err, f"written while the run's MJCF file was at {tmp_path / 'then' / 'arm.xml'}",
             f"give --arm {now}")
    code, err = run_cli(capsys, "evaluate", story, "--out", tmp_path / "e.json", "--arm", now)
    assert code == 0, err
    # the finished run's MJCF moved once more, config.yaml edited to say where: a resume has
    # nothing to train, so it reports the run, as before the edit
    (tmp_path / "now").rename(tmp_path / "later")
    text = (run / "config.yaml").read_text()
    (run / "config.yaml").write_text(text.replace(str(now), str(tmp_path / "later" / "arm.xml")))
    code, err = run_cli(capsys, "train", "--resume", run, "-q")
    assert code == 0, err


def test_an_agent_whose_mjcf_was_moved_is_opened_with_arm_and_the_same_model_only(
        finished, tmp_path, capsys, monkeypatch):
    moved = tmp_path / "now" / "arm.xml"
    moved.parent.mkdir()
    shutil.copy(data_dir("assets") / "arm_2dof.xml", moved)
    data = torch.load(finished / "agent.pt", weights_only=True)
    assert data["model"]["digest"]
    data["config"]["env"]["arm"] = str(tmp_path / "then" / "arm.xml")  # trained there
    torch.save(data, tmp_path / "agent.pt")
    out = tmp_path / "e.json"
    code, err = run_cli(capsys, "evaluate", tmp_path / "agent.pt", "--out", out)
    assert code == 2
    one_line(err, "env.arm: MJCF file not found", "--arm PATH names where it is now")
    code, err = run_cli(capsys, "evaluate", tmp_path / "agent.pt", "--out", out, "--arm", moved)
    assert code == 0, err
    assert json.loads(out.read_text())["agent"] == str(tmp_path / "agent.pt")
    edited = tmp_path / "edited.xml"
    text = moved.read_text()
    assert text.count('kp="') >= 1
    edited.write_text(text.replace('kp="', 'kp="2', 1))
    for arm, needle in [(edited, f"--arm: {edited} is not the model {tmp_path / 'agent.pt'} "
                                 "was trained on: its compiled model differs"),
                        (tmp_path / "none.xml", "--arm: env.arm: MJCF file not found")]:
        code, err = run_cli(capsys, "evaluate", tmp_path / "agent.pt", "--out", out, "--arm", arm)
        assert code == 2
        one_line(err, needle, "give --arm the MJCF file it was trained on" if arm == edited
                 else "")
    data["model"]["mujoco"] = "0.0.1"  # the digest cannot say: --arm is refused, not warned
    torch.save(data, tmp_path / "old.pt")
    code, err = run_cli(capsys, "evaluate", tmp_path / "old.pt", "--out", out, "--arm", moved)
    assert code == 2
    one_line(err, f"--arm: {tmp_path / 'old.pt'} was written under MuJoCo 0.0.1, this is "
             f"{mujoco.__version__}, so whether {moved} is its model cannot be checked; drop "
             f"--arm (with the MJCF file at {tmp_path / 'then' / 'arm.xml'}, the agent runs with "
             "a warning), or use MuJoCo 0.0.1")
    from arm_reach import render, video
    drawn = []  # no OpenGL here: the rollouts run, their drawing is left out
    monkeypatch.setattr(render, "probe_gl", lambda: None)
    monkeypatch.setattr(video, "probe_gl", lambda: None)  # (before the rollouts, too)
    monkeypatch.setattr(render, "check_ffmpeg", lambda: "ffmpeg")
    monkeypatch.setattr(video, "render_traces",
                        lambda physics, traces, path, **kw: drawn.append(traces) or 1)
    code, err = run_cli(capsys, "video", tmp_path / "agent.pt", "--out", tmp_path / "v.mp4",
                        "--targets", "1", "--arm", moved)
    assert code == 0, err
    assert len(drawn) == 1 and len(drawn[0]) == 1  # the rollout ran on the moved arm
    code, err = run_cli(capsys, "video", finished, "--curriculum", "--story", "1", "--arm", moved)
    assert code == 2
    one_line(err, "--arm: not with --curriculum")


def test_an_empty_recording_is_named_as_one(tmp_path):
    from arm_reach.training.recording import load_traces, save_traces
    (tmp_path / "story_0001.npz").write_bytes(b"")
    with pytest.raises(ValueError, match="story_0001.npz: not a readable recording"):
        load_traces(tmp_path / "story_0001.npz")
    save_traces(tmp_path / "story_0002.npz", [])  # an archive of no episode: no video
    with pytest.raises(ValueError, match="story_0002.npz: not a readable recording "
                                         r"\(ValueError: it holds no episode\)"):
        load_traces(tmp_path / "story_0002.npz")


@pytest.mark.parametrize("key, value, said", [
    ("target_position", [0.1, 0.2], "target_position holds [0.1 0.2], where three finite numbers"),
    ("target_size", float("nan"), "target_size holds nan, where a size in metres above 0"),
    ("target_size", -0.01, "target_size holds -0.01, where a size in metres above 0"),
    ("qpos", [[0.0, "x"]], "qpos holds [['0.0' 'x']], where finite joint angles"),
    ("qpos", [[0.0, float("nan")]], "qpos holds [[ 0. nan]], where finite joint angles"),
    ("success", "no", "success holds 'no', where true or false")])
def test_a_recording_with_a_value_train_never_writes_is_named(tmp_path, key, value, said):
    """Checked before any drawing: a target of two numbers failed inside the renderer, after
    EGL and ffmpeg had started; NaN sizes and poses, and a success of "no", went through."""
    import numpy as np

    from arm_reach.training.recording import EpisodeTrace, load_traces, save_traces
    good = EpisodeTrace(qpos=[np.zeros(2), np.ones(2)], target_position=np.array([0.1, 0.2, 0]),
                        target_size=0.05, success=True, caption="story 1")
    path = tmp_path / "story_0001.npz"
    save_traces(path, [good, good])
    back = load_traces(path)[1]
    assert np.array_equal(np.array(back.qpos), np.array(good.qpos)) and back.success
    arrays = dict(np.load(path))
    arrays[f"1/{key}"] = np.asarray(value)
    np.savez_compressed(path, **arrays)
    with pytest.raises(ValueError) as e:
        load_traces(path)
    assert str(e.value).startswith(f"{path}: a damaged recording (episode 1: {said}")


def test_an_unfinished_run_given_to_evaluate_points_to_its_story_agents(stopped, capsys):
    code, err = run_cli(capsys, "evaluate", stopped)
    assert code == 2
    one_line(err, "the run is not finished", str(stopped / "checkpoints" / "story_0001.pt"))
    code, err = run_cli(capsys, "evaluate", stopped / "checkpoint.pt")
    assert code == 2
    one_line(err, "a run's resume checkpoint, not an agent file", "story_NNNN.pt")


@pytest.mark.parametrize("key,value", [("wall_s", "12 s"), ("wall_s", None),
                                       ("final_eval", [1, 2])])
def test_a_resume_checkpoint_field_of_the_wrong_type_is_named(stopped, capsys, key, value):
    state = torch.load(stopped / "checkpoint.pt", weights_only=False)
    state[key] = value
    torch.save(state, stopped / "checkpoint.pt")
    rows = (stopped / "stories.csv").read_text()
    code, err = run_cli(capsys, "train", "--resume", stopped, "-q")
    assert code == 2
    one_line(err, "checkpoint.pt: not a resume checkpoint", f"{key} is {type(value).__name__}")
    assert (stopped / "stories.csv").read_text() == rows


def test_a_recording_that_is_not_an_archive_or_is_corrupt_is_named(tmp_path):
    import numpy as np

    from arm_reach.training.recording import load_traces
    path = tmp_path / "story_0001.npz"
    with open(path, "wb") as f:
        np.save(f, np.zeros(3))  # one array, under an archive's name
    with pytest.raises(ValueError, match="story_0001.npz: not a readable recording"):
        load_traces(path)
    np.savez_compressed(path, n=1, **{"0/qpos": np.arange(5000.0)})
    data = bytearray(path.read_bytes())
    start = data.index(b"0/qpos.npy") + 200  # inside the deflated array
    data[start:start + 64] = bytes(64)
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="story_0001.npz: not a readable recording"):
        load_traces(path)


def test_a_resume_removes_what_a_killed_write_left_and_nothing_else(stopped, capsys):
    (stopped / "recordings").mkdir(exist_ok=True)
    left = [stopped / ".checkpoint.pt.k2x9_q1a.tmp", stopped / ".episodes.csv.abcdefgh.tmp",
            stopped / "checkpoints" / ".story_0002.pt.0a1b2c3d.tmp",
            stopped / "recordings" / ".story_0002.npz.zz9_0a1b.tmp"]
    mine = [stopped / ".notes.abcdefgh.tmp", stopped / "checkpoints" / ".best.pt.0a1b2c3d.tmp",
            stopped / "notes.txt"]
    for p in left + mine:
        p.write_bytes(b"half a file")
    code, err = run_cli(capsys, "train", "--resume", stopped, "-q")
    assert code == 0, err
    assert not any(p.exists() for p in left)
    assert all(p.read_bytes() == b"half a file" for p in mine)


def test_a_resume_without_the_compiler_it_began_with_says_what_can_be_done(stopped, capsys,
                                                                          monkeypatch):
    from arm_reach.agents import native
    monkeypatch.setattr(native, "_lib", None)
    monkeypatch.setenv("ARM_REACH_CACHE", str(stopped.parent / "cache"))
    monkeypatch.setenv("CC", "/no/such/cc")
    rows = (stopped / "stories.csv").read_text()
    code, err = run_cli(capsys, "train", "--resume", stopped, "-q")
    assert code == 4
    one_line(err, "agent.update: native", "a run resumes only with the config it began with",
             "resume it on a machine that has what it asks for")
    assert (stopped / "stories.csv").read_text() == rows


def _lacking(monkeypatch, lacks: str, run: Path | None = None) -> str:
    """This machine made to lack what a run asks for: its CUDA device, or memory."""
    if lacks == "device":
        monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
        text = (run / "config.yaml").read_text()
        assert "device: cpu" in text
        atomic_write_text(run / "config.yaml", text.replace("device: cpu", "device: cuda"))
        return "agent.device: 'cuda' but this torch has no CUDA device"
    from arm_reach.agents import ddpg
    from arm_reach.training import run as run_module
    for module in (ddpg, run_module):
        monkeypatch.setattr(module, "physical_memory", lambda: 4096)
    return "more than this machine's 0.0 GiB"


@pytest.mark.parametrize("lacks", ["device", "memory"])
def test_a_resume_on_a_machine_that_lacks_what_it_began_with_says_what_can_be_done(
        stopped, capsys, monkeypatch, lacks):
    """(Editing the config to what this machine has would be refused: a run resumes only
    with the config it began with.)"""
    said = _lacking(monkeypatch, lacks, stopped)
    rows = (stopped / "stories.csv").read_text()
    code, err = run_cli(capsys, "train", "--resume", stopped, "-q")
    assert code == 2
    one_line(err, said, "a run resumes only with the config it began with",
             "resume it on a machine that has what it asks for, or train anew")
    assert (stopped / "stories.csv").read_text() == rows


def test_a_comparison_whose_begun_runs_this_machine_cannot_hold_says_what_can_be_done(
        tmp_path, capsys, monkeypatch):
    from arm_reach.compare import members
    over = ["story.count=2", "story.max_episodes=4"]
    args = ["compare", "smoke", "--seeds", "1", "--conditions", "simplification", "-q",
            *[a for o in over for a in ("--set", o)], "--out", tmp_path / "cmp"]
    said = _lacking(monkeypatch, "memory")
    code, err = run_cli(capsys, *args)  # nothing begun: what this machine lacks, no more
    assert code == 2
    one_line(err, said)
    assert "begun" not in err and not (tmp_path / "cmp").exists()
    monkeypatch.undo()
    run = tmp_path / "cmp" / "simplification_seed0"
    with pytest.raises(KeyboardInterrupt):
        train(members("smoke", 1, ["simplification"], over)[0].config, run,
              on_story=_stop_after_first_story)
    rows = (run / "stories.csv").read_text()
    said = _lacking(monkeypatch, "memory")
    code, err = run_cli(capsys, *args)
    assert code == 2
    one_line(err, said, f"the runs begun in {tmp_path / 'cmp'} (1, such as "
             "simplification_seed0) resume only with the config they began with",
             "or give a new --out")
    assert (run / "stories.csv").read_text() == rows


def test_a_comparison_that_fits_one_run_at_a_time_says_so(tmp_path, capsys, monkeypatch):
    from arm_reach.config import MachineLacks
    from arm_reach.training import run as run_module
    real = run_module.check_memory

    def fits_one(config, members=1, replay=True):
        real(config, members, replay)
        if members > 1:
            raise MachineLacks(f"memory.capacity: {members} runs at once do not fit")
    monkeypatch.setattr(run_module, "check_memory", fits_one)
    out = tmp_path / "cmp"
    code, err = run_cli(capsys, "compare", "smoke", "--seeds", "2", "--conditions", "baseline",
                        "-q", "--out", out)
    assert code == 2
    one_line(err, "memory.capacity: 2 runs at once do not fit; one run at a time fits: "
             "--workers 1, without --lockstep")
    assert not out.exists()


def test_finished_runs_need_no_compiler_to_be_resumed_or_reported(finished, comparison,
                                                                   capsys, monkeypatch):
    from arm_reach.agents import native
    monkeypatch.setattr(native, "_lib", None)
    monkeypatch.setenv("ARM_REACH_CACHE", str(finished.parent / "cache"))
    monkeypatch.setenv("CC", "/no/such/cc")
    code, err = run_cli(capsys, "train", "--resume", finished, "-q")
    assert code == 0 and "Error" not in err and "error" not in err, err
    code, err = run_cli(capsys, "compare", "smoke", "--seeds", "2", "--conditions",
                        "simplification", "--out", comparison, "-q")
    assert code == 0, err
    assert (comparison / "results.md").is_file()


def test_a_resume_or_evaluation_on_an_edited_model_is_refused_not_on_a_new_comment(tmp_path,
                                                                                 capsys):
    from arm_reach.resources import data_dir
    arm = tmp_path / "arm.xml"
    xml = (data_dir("assets") / "arm_2dof.xml").read_text()
    arm.write_text(xml)
    run = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        train(load_config("smoke", [f"env.arm={arm}"]), run, on_story=_stop_after_first_story)
    rows = (run / "stories.csv").read_text()
    arm.write_text(xml.replace('kp="2"', 'kp="3"'))  # stiffer servos: other physics
    code, err = run_cli(capsys, "train", "--resume", run, "-q")
    assert code == 2
    one_line(err, f"env.arm: the model {arm} is not the one this run was trained on",
             "put the MJCF file back")
    assert (run / "stories.csv").read_text() == rows
    story_agent = run / "checkpoints" / "story_0001.pt"  # an agent file holds the digest too
    code, err = run_cli(capsys, "evaluate", story_agent, "--out", tmp_path / "e.json")
    assert code == 2
    one_line(err, f"env.arm: the model {arm} is not the one {story_agent} was trained on",
             "it would run on another physics")
    assert not (tmp_path / "e.json").exists()
    arm.write_text("<!-- the same model, and a word about it -->\n" + xml)
    code, err = run_cli(capsys, "train", "--resume", run, "-q")
    assert code == 0, err


def test_a_checkpoint_from_before_the_model_digest_resumes_to_the_same_run(runs, stopped,
                                                                          capsys):
    state = torch.load(stopped / "checkpoint.pt", weights_only=False)
    assert state["model"]["digest"]  # what checkpoints hold now
    del state["model"]
    torch.save(state, stopped / "checkpoint.pt")
    code, err = run_cli(capsys, "train", "--resume", stopped, "-q")
    assert code == 0, err
    assert_same_agent(stopped / "agent.pt", runs[0] / "agent.pt")  # as if never stopped


def test_a_checkpoint_of_another_mujoco_resumes_with_a_warning(stopped, capsys, caplog):
    state = torch.load(stopped / "checkpoint.pt", weights_only=False)
    state["model"] = {"digest": "0" * 16, "mujoco": "2.0.0"}
    torch.save(state, stopped / "checkpoint.pt")
    code, err = run_cli(capsys, "train", "--resume", stopped, "-q")
    assert code == 0, err
    assert "written under MuJoCo 2.0.0" in caplog.text


def test_the_model_digest_is_the_numbers_not_where_the_files_lie(tmp_path):
    """A model with a mesh file digests the same when its folder moves, not when the mesh
    changes."""
    import dm_control

    from arm_reach.env import model_digest
    from arm_reach.resources import data_dir
    meshes = Path(dm_control.__file__).parent / "third_party" / "kinova" / "meshes_decimated"
    xml = (data_dir("assets") / "arm_2dof.xml").read_text().replace(
        "<worldbody>", '<asset><mesh name="m" file="mesh.stl"/></asset>\n  <worldbody>\n'
        '    <geom type="mesh" mesh="m" contype="0" conaffinity="0"/>', 1)
    digests = []
    for folder, mesh in (("a", "base.stl"), ("b/c", "base.stl"), ("d", "arm.stl")):
        (tmp_path / folder).mkdir(parents=True)
        shutil.copy(meshes / mesh, tmp_path / folder / "mesh.stl")
        (tmp_path / folder / "arm.xml").write_text(xml)
        digests.append(model_digest(tmp_path / folder / "arm.xml")["digest"])
    assert digests[0] == digests[1] != digests[2]


def test_a_run_file_that_is_a_folder_is_named_as_such(comparison, finished, capsys):
    """config.yaml, agent.pt or a recording that is a folder: the run is damaged, said so,
    not "no config.yaml", "not finished" or "no recording of story 1"."""
    from arm_reach.training.recording import recording_path
    run = comparison / "simplification_seed0"
    (run / "agent.pt").unlink()
    (run / "agent.pt").mkdir()
    for argv in (["report", comparison], ["export", comparison, "--condition", "simplification",
                                          "--out", comparison.parent / "a.pt"]):
        code, err = run_cli(capsys, *argv)
        assert code == 2
        one_line(err, f"{run / 'agent.pt'}: a folder, where the run's final agent belongs; the "
                 "run folder is damaged")
    (finished / "recordings").mkdir(exist_ok=True)
    (finished / "recordings" / "story_0001.npz").mkdir()
    with pytest.raises(ValueError, match=re.escape(
            f"{finished / 'recordings' / 'story_0001.npz'}: a folder, where the recording of "
            "story 1 belongs")):
        recording_path(finished, 1)
    (finished / "config.yaml").unlink()
    (finished / "config.yaml").mkdir()
    code, err = run_cli(capsys, "train", "--resume", finished)
    assert code == 2
    one_line(err, f"{finished / 'config.yaml'}: a folder, where the run's config file belongs; "
             "the run folder is damaged")
    assert not list(comparison.parent.glob("a.*"))
