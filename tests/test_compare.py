import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import assert_same_agent, unstable_arm, without_wall

from arm_reach.cli import main
from arm_reach.compare import compare, members, new_stories, steps_done
from arm_reach.config import ConfigError
from arm_reach.io import read_csv
from arm_reach.training.run import train

FIGURES = ("figure4_target_size.png", "figure5_train_success.png", "figure6_test_success.png",
           "figure7_cum_steps.png", "figure8_reliability.png", "figure9_solved.png")
TINY = ["--set", "story.count=1", "--set", "story.max_episodes=4"]


def test_new_stories_reports_each_story_once_and_one_written_again_again(tmp_path):
    path = tmp_path / "m" / "stories.csv"
    path.parent.mkdir()

    def write(n: int) -> None:
        path.write_text("story,steps\n" + "".join(f"{i},{10 * i}\n" for i in range(1, n + 1)))

    shown = {"m": (0, 0), "not_begun": (0, 0)}
    write(2)
    assert [r["story"] for _, r in new_stories(tmp_path, shown)] == ["1", "2"]
    assert new_stories(tmp_path, shown) == []
    write(1)  # a resume drops a story written before its checkpoint ...
    assert new_stories(tmp_path, shown) == []
    write(2)  # ... and runs it again
    assert [(n, r["story"]) for n, r in new_stories(tmp_path, shown)] == [("m", "2")]
    path.write_text("story,steps\n1,10\n2,20\n3")  # a row cut short: skipped for now ...
    assert new_stories(tmp_path, shown) == []
    write(3)  # ... and read at the next call
    assert [r["story"] for _, r in new_stories(tmp_path, shown)] == ["3"]


def test_compare_local_then_rerun_skips_and_report(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "smoke", "--seeds", "2", "--out", str(out), "-q", *TINY]) == 0
    names = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert names == ["baseline_seed0", "baseline_seed1", "simplification_seed0",
                     "simplification_seed1"]
    for n in names:
        assert (out / n / "agent.pt").is_file()
    sizes = {float(e["target_size"]) for e in read_csv(out / "baseline_seed0" / "episodes.csv")}
    assert sizes == {0.04}  # the baseline never grows the target
    for f in FIGURES:
        assert (out / f).stat().st_size > 5000
    text = (out / "results.md").read_text()
    assert "simplification / baseline" in text and "| baseline | 2 (2) |" in text
    # one line per finished story and member, with its figures, bar or no bar (-q)
    lines = [ln for ln in capsys.readouterr().out.splitlines() if " story 1: " in ln]
    assert sorted(ln.split(" ")[0] for ln in lines) == names, lines
    row = read_csv(out / "baseline_seed0" / "stories.csv")[0]
    line = next(ln for ln in lines if ln.startswith("baseline_seed0 "))
    assert f"{row['episodes']} episodes, {int(row['steps']):,} steps, solved " in line, line
    assert line.endswith(" learning steps/s of wall time"), line
    # a rerun finds every member finished and trains nothing
    stamp = (out / "baseline_seed0" / "agent.pt").stat().st_mtime_ns
    assert main(["compare", "smoke", "--seeds", "2", "--out", str(out), "-q", *TINY]) == 0
    assert " story 1: " not in capsys.readouterr().out  # nothing trained, nothing new to say
    assert (out / "baseline_seed0" / "agent.pt").stat().st_mtime_ns == stamp
    assert main(["report", str(out)]) == 0
    # the same folder with another config is refused before any work, naming the key: it
    # would otherwise skip the finished members and report the old runs as the new
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    capsys.readouterr()
    assert main(["compare", "smoke", "--seeds", "2", "--out", str(out), "-q", *TINY,
                 "--set", "agent.tau=0.5"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "agent.tau: 0.001 there, 0.5 here" in err, err
    assert err.endswith("give a new --out, or add what it was run with: --set agent.tau=0.001")
    # and so are new members beside runs of another config, which the report would set
    # side by side
    assert main(["compare", "smoke", "--seeds", "1", "--first-seed", "5", "--out", str(out),
                 "-q", *TINY, "--set", "agent.tau=0.5"]) == 2
    assert "baseline_seed0 was run with another config" in capsys.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before
    # the median member ships as an agent file that evaluate and video take
    ship = tmp_path / "agents" / "shipped.pt"
    assert main(["export", str(out), "--condition", "simplification", "--out", str(ship)]) == 0
    info = json.loads(ship.with_suffix(".json").read_text())
    tests = info["final_test_success"]
    assert sorted(tests) == ["simplification_seed0", "simplification_seed1"]
    lower = min(tests, key=lambda k: (tests[k], k))  # the lower middle of two
    assert info["member"] == lower
    assert ship.read_bytes() == (out / lower / "agent.pt").read_bytes()
    assert ship.with_suffix(".yaml").read_text() == (out / lower / "config.yaml").read_text()
    assert main(["evaluate", str(ship), "--out", str(tmp_path / "e.json")]) == 0
    assert main(["export", str(out), "--condition", "baseline", "--member", "baseline_seed1",
                 "--out", str(ship)]) == 0
    assert json.loads(ship.with_suffix(".json").read_text())["member"] == "baseline_seed1"
    # a condition with a run not finished has no final median; nothing is written
    partial = tmp_path / "partial"
    shutil.copytree(out / "baseline_seed0", partial / "baseline_seed0")
    shutil.copytree(out / "baseline_seed1", partial / "baseline_seed1")
    (partial / "baseline_seed1" / "agent.pt").unlink()
    (partial / "baseline_seed2").mkdir()  # inside its first story: no stories.csv yet
    shutil.copy(out / "baseline_seed0" / "config.yaml", partial / "baseline_seed2")
    capsys.readouterr()
    for argv, needle in ((["--condition", "baseline"],
                          "baseline_seed1 (1 stories), baseline_seed2 (0 stories) not finished"),
                         (["--condition", "nope"], "--condition: allowed are ['baseline']"),
                         (["--condition", "baseline", "--member", "baseline_seed1"],
                          "--member baseline_seed1: not finished")):
        assert main(["export", str(partial), *argv, "--out", str(tmp_path / "x.pt")]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err, err
    assert not list(tmp_path.glob("x.*"))


def test_compare_resumes_a_killed_member(tmp_path):
    over = ["story.count=3", "story.max_episodes=4"]
    args = ["compare", "smoke", "--seeds", "1", "--conditions", "simplification", "-q",
            *[a for o in over for a in ("--set", o)]]
    ref = train(members("smoke", 1, ["simplification"], over)[0].config, tmp_path / "ref")
    out = tmp_path / "cmp"
    run = out / "simplification_seed0"
    proc = subprocess.Popen([sys.executable, "-m", "arm_reach.cli", *args, "--out", str(out)],
                            env={**os.environ, "MUJOCO_GL": "disable"}, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = run / "checkpoint.pt"  # written last at a story's end, whole (renamed into place)
    deadline = time.time() + 300
    while time.time() < deadline and not ckpt.is_file():
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the command and its worker processes
    proc.wait()
    assert not (run / "agent.pt").exists()
    kept = torch.load(ckpt, weights_only=False)["next_story"]
    assert kept >= 1  # else this test would show no resume
    before = read_csv(run / "stories.csv")
    assert main([*args, "--out", str(out)]) == 0
    after = read_csv(run / "stories.csv")
    assert after[:kept] == before[:kept]  # resumed, not run again: even wall_s is kept
    assert without_wall(after) == without_wall(read_csv(ref / "stories.csv"))
    assert_same_agent(run / "agent.pt", ref / "agent.pt")


def test_workers_are_a_count_as_an_int_or_a_numpy_integer():
    import numpy as np

    from arm_reach.compare import check_workers
    for ok in (1, np.int64(2), 1024):
        check_workers(ok)
    for bad in (0, 1025, True, 2.0, "2", None):
        with pytest.raises(ValueError, match=re.escape("--workers: must be 1..1024")):
            check_workers(bad)


def test_members_refuse_a_bad_override():
    """(The CLI's bad arguments to `compare` are among test_cli_errors' cases.)"""
    with pytest.raises(ConfigError, match=re.escape("agent.bogus: unknown key")):
        members("smoke", 1, ["baseline"], ["agent.bogus=1"])
    # arguments of the wrong type, named (a lone string was read a character at a time)
    for args, needle in [(("smoke", 1, ["baseline"], "agent.tau=0.1"), "overrides: a list of"),
                         (("smoke", "2", ["baseline"]), "seeds: an integer, got str '2'"),
                         (("smoke", True, ["baseline"]), "seeds: an integer, got bool True"),
                         (("smoke", 1, "baseline"), "conditions: a list of conditions"),
                         (("smoke", 1, ["baseline"], [], 1.0), "first_seed: an integer")]:
        with pytest.raises(TypeError, match=re.escape(needle)):
            members(*args)
    assert [m.config.seed for m in members("smoke", np.int64(2), ["baseline"])] == [0, 1]



def test_compare_of_no_members_is_refused_and_makes_no_folder(tmp_path):
    with pytest.raises(ValueError, match="todo: no members to run"):
        compare([], tmp_path / "cmp")
    assert not (tmp_path / "cmp").exists()


def test_members_start_begun_first_then_seed_by_seed(tmp_path):
    """One a worker: the conditions of a seed side by side, so that a comparison stopped
    early holds matched pairs; a member already begun goes first."""
    from arm_reach.compare import run_order
    todo = members("smoke", 3, ["baseline", "simplification"])
    assert [m.name for m in run_order(todo, tmp_path)] == [
        "baseline_seed0", "simplification_seed0", "baseline_seed1", "simplification_seed1",
        "baseline_seed2", "simplification_seed2"]
    (tmp_path / "simplification_seed2").mkdir()
    (tmp_path / "simplification_seed2" / "config.yaml").write_text("seed: 2\n")
    assert [m.name for m in run_order(todo, tmp_path)][:2] == ["simplification_seed2",
                                                               "baseline_seed0"]


def test_ray_backend_without_ray_says_how_to_install(monkeypatch, tmp_path):
    from arm_reach import distributed
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(ValueError, match=r"pip install 'arm-reach\[ray\]'"):
        distributed.run_ray(members("smoke", 1, ["baseline"]), tmp_path, None)


def _can_make_netns() -> bool:
    return os.geteuid() == 0 and shutil.which("ip") is not None


def test_ray_backend_on_a_python_without_safe_untar_is_refused(monkeypatch):
    import importlib.util
    import tarfile

    from arm_reach import distributed
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: object())  # ray "installed"
    monkeypatch.delattr(tarfile, "data_filter")  # as on Python 3.10.0-3.10.11
    with pytest.raises(ValueError, match=r"--backend ray: needs Python 3\.10\.12, 3\.11\.4"):
        distributed.check_ray()


@pytest.mark.skipif(not _can_make_netns(), reason="needs root and iproute2 (CI runs as root)")
def test_compare_through_a_real_ray_cluster(tmp_path):
    """A real Ray head in a network namespace whose only address is 127.0.0.1."""
    pytest.importorskip("ray")
    ns = f"arm-reach-test-{os.getpid()}"
    bindir = Path(sys.executable).parent
    out = tmp_path / "cmp"
    script = tmp_path / "ray.sh"
    script.write_text(f"""
set -eu
export HOME={tmp_path}/home RAY_USAGE_STATS_ENABLED=0 MUJOCO_GL=disable
mkdir -p "$HOME"
ip link set lo up
"{bindir}/ray" get-auth-token --generate > /dev/null
"{bindir}/ray" start --head --node-ip-address=127.0.0.1 --port=6390 --num-cpus=2 \\
    --disable-usage-stats --include-dashboard=false > "{tmp_path}/ray_start.log" 2>&1
trap '"{bindir}/ray" stop --force > /dev/null 2>&1' EXIT
"{sys.executable}" -m arm_reach.cli compare smoke --seeds 1 --out "{out}" --backend ray \\
    --address 127.0.0.1:6390 -q --set story.count=1 --set story.max_episodes=4
set +e  # a member that diverges on the cluster
"{sys.executable}" -m arm_reach.cli compare smoke --seeds 1 --conditions baseline -q \\
    --out "{tmp_path}/unstable" --backend ray --address 127.0.0.1:6390 \\
    --set env.arm="{unstable_arm(tmp_path)}" 2> "{tmp_path}/unstable.err"
echo $? > "{tmp_path}/unstable.rc"
""")
    subprocess.run(["ip", "netns", "add", ns], check=True)
    try:
        proc = subprocess.run(["ip", "netns", "exec", ns, "bash", str(script)],
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    finally:
        subprocess.run(["ip", "netns", "del", ns], check=False)
    # each member is the run `train` makes of its config here
    for m in members("smoke", 1, ["baseline", "simplification"], ["story.count=1",
                                                                  "story.max_episodes=4"]):
        ref = train(m.config, tmp_path / "ref" / m.name)
        assert without_wall(read_csv(out / m.name / "stories.csv")) == without_wall(
            read_csv(ref / "stories.csv")), m.name
        assert (out / m.name / "episodes.csv").read_text() == (ref / "episodes.csv").read_text()
        assert_same_agent(out / m.name / "agent.pt", ref / "agent.pt")
    results = (out / "results.md").read_text()
    assert "| baseline | 1 (1) |" in results and "| simplification | 1 (1) |" in results
    err = (tmp_path / "unstable.err").read_text().strip()
    assert (tmp_path / "unstable.rc").read_text().strip() == "3", err
    # (Ray's own log may say, before it, that this namespace has no route out)
    last = err.splitlines()[-1]
    assert "Traceback" not in err and last.startswith("arm-reach compare: training stopped:"), err
    assert "baseline_seed0: the simulation went unstable" in last, err


def test_members_failing_on_a_cluster_are_one_error_of_the_right_kind():
    from arm_reach.distributed import failure, members_failed
    from arm_reach.errors import NativeBuildError, RunExistsError, TrainingDiverged, WorkerLost

    class Wrapped(Exception):  # as Ray's RayTaskError holds the task's own error
        def __init__(self, cause):
            super().__init__("Traceback (most recent call last):\n  ...")
            self.cause = cause

    def kind(*errors):
        return members_failed([(f"baseline_seed{i}", failure(e)) for i, e in enumerate(errors)])

    e = kind(Wrapped(TrainingDiverged("non-finite loss\nmore")),
             Wrapped(ValueError("env.arm: no such file")))
    assert isinstance(e, TrainingDiverged)
    assert str(e) == "baseline_seed0: non-finite loss; baseline_seed1: env.arm: no such file"
    e = kind(ValueError("env.arm: no such file"))
    assert type(e) is ValueError and "where the cluster's workers can read it" in str(e)
    e = kind(RunExistsError("runs/x exists and is not empty"))
    assert type(e) is ValueError and "workers can read" not in str(e)
    assert isinstance(kind(NativeBuildError("agent.update: native needs a C compiler")),
                      NativeBuildError)
    assert isinstance(kind(MemoryError("cannot allocate")), MemoryError)
    e = kind(Wrapped(torch.OutOfMemoryError("CUDA out of memory. Tried to allocate 2 GiB\n...")))
    assert type(e) is MemoryError and "Tried to allocate 2 GiB (on the GPU: agent.batch_size" in (
        str(e))
    e = kind(RuntimeError("node died"))
    assert isinstance(e, WorkerLost) and "RuntimeError: node died" in str(e)
    assert "same command retries" in str(e)


@pytest.mark.parametrize("workers", [1, 2])  # in this process; two groups of two processes
def test_lockstep_members_write_the_runs_that_train_writes(tmp_path, workers):
    over = ["story.count=2", "story.max_episodes=5"]
    out = tmp_path / "lock"
    assert main(["compare", "smoke", "--seeds", "2", "--lockstep", "--workers", str(workers),
                 "--out", str(out), "-q", *[a for o in over for a in ("--set", o)]]) == 0
    for m in members("smoke", 2, ["baseline", "simplification"], over):
        ref = train(m.config, tmp_path / "ref" / m.name)
        assert without_wall(read_csv(out / m.name / "stories.csv")) == without_wall(
            read_csv(ref / "stories.csv")), m.name
        assert (out / m.name / "episodes.csv").read_text() == (ref / "episodes.csv").read_text()
        assert_same_agent(out / m.name / "agent.pt", ref / "agent.pt")
    names = [m.name for m in members("smoke", 2, ["baseline", "simplification"], over)]
    assert steps_done(out, names) == sum(  # the bar's learning steps, from progress.json
        int(read_csv(out / n / "stories.csv")[-1]["cum_steps"]) for n in names)


def test_first_seed_names_and_seeds_the_members():
    todo = members("smoke", 2, ["baseline", "simplification"], [], first_seed=6)
    assert [m.name for m in todo] == ["baseline_seed6", "baseline_seed7",
                                      "simplification_seed6", "simplification_seed7"]
    assert [m.config.seed for m in todo] == [6, 7, 6, 7]
    assert members("smoke", 1, ["baseline"])[0].config.seed == 0


def test_lockstep_groups_are_dealt_by_the_stories_left(tmp_path):
    """A resumed comparison deals its members so that every group has about as many stories
    left; fresh members are dealt in turn."""
    from arm_reach.compare import deal, members
    todo = members("smoke", 3, ["baseline", "simplification"], ["story.count=10"])
    def names(groups):
        return [[m.name for m in g] for g in groups]
    assert names(deal(todo, tmp_path, 2)) == [[m.name for m in todo[0::2]],
                                              [m.name for m in todo[1::2]]]
    done = {"baseline_seed0": 9, "baseline_seed1": 9, "baseline_seed2": 2,
            "simplification_seed0": 8, "simplification_seed1": 3, "simplification_seed2": 0}
    for name, n in done.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "stories.csv").write_text("story\n" + "".join(f"{i}\n" for i in
                                                                       range(1, n + 1)))
    groups = deal(todo, tmp_path, 2)
    left = [sum(10 - done[m.name] for m in g) for g in groups]
    assert sorted(left) == [14, 15]  # of 29: as even as whole members allow
    assert sorted(m.name for g in groups for m in g) == sorted(done)
    assert len(deal(todo[:1], tmp_path, 2)) == 1


def test_a_stop_file_stops_every_run_at_a_story_end_and_the_rerun_resumes_exactly(tmp_path,
                                                                                   capsys):
    """OUT/STOP, made while a lockstep group trains: each member stops at the end of its
    story (none is lost half-way), the command says so, and the same command again finishes
    the runs as if they had never stopped."""
    from arm_reach.compare import STOP, compare
    over = ["story.count=3", "story.max_episodes=5"]
    todo = members("smoke", 2, ["baseline", "simplification"], over)
    out = tmp_path / "cmp"

    def stop_after_first_story(*_):
        if any((out / m.name / "stories.csv").is_file() for m in todo):
            (out / STOP).touch()
    compare(todo, out, workers=1, lockstep=True, on_progress=stop_after_first_story)
    for m in todo:
        rows = read_csv(out / m.name / "stories.csv")
        state = torch.load(out / m.name / "checkpoint.pt", weights_only=False)
        assert 1 <= len(rows) < 3 and state["next_story"] == len(rows), m.name
        assert not (out / m.name / "agent.pt").exists()
    argv = ["compare", "smoke", "--seeds", "2", "--lockstep", "--workers", "1", "--out", str(out),
            "-q", *[a for o in over for a in ("--set", o)]]
    (out / STOP).touch()
    assert main(argv) == 0  # a stop file left from before is removed: the runs go on
    assert "stopped as asked" not in capsys.readouterr().out
    assert not (out / STOP).exists()
    for m in todo:
        ref = train(m.config, tmp_path / "ref" / m.name)
        assert (out / m.name / "episodes.csv").read_text() == (ref / "episodes.csv").read_text()
        assert_same_agent(out / m.name / "agent.pt", ref / "agent.pt")


def test_compare_says_which_runs_a_stop_left_unfinished(tmp_path, capsys, monkeypatch):
    from arm_reach import compare as cmp
    monkeypatch.setattr(cmp, "stop_asked", lambda out: lambda: True)  # stop at once
    argv = ["compare", "smoke", "--seeds", "1", "--lockstep", "--workers", "1", "--out",
            str(tmp_path / "cmp"), "-q", *TINY]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "stopped as asked: 2 runs unfinished (baseline_seed0, simplification_seed0)" in printed


def test_deal_gives_every_group_a_member_even_with_none_left_to_run(tmp_path):
    """Members killed after their last story but before agent.pt have no stories left; they
    still go to separate groups, and no group is empty."""
    from arm_reach.compare import deal
    todo = members("smoke", 2, ["baseline"], ["story.count=2"])
    for m in todo:
        (tmp_path / m.name).mkdir()
        (tmp_path / m.name / "stories.csv").write_text("story\n1\n2\n")
    assert [len(g) for g in deal(todo, tmp_path, 2)] == [1, 1]
    assert [len(g) for g in deal(todo, tmp_path, 5)] == [1, 1]


def test_a_lockstep_rerun_of_a_finished_comparison_has_nothing_to_do(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "smoke", "--seeds", "1", "--lockstep", "--workers", "1", "--out",
            str(out), "-q", *TINY]
    assert main(argv) == 0
    runs = [out / "baseline_seed0", out / "simplification_seed0"]
    before = {p: (p.stat().st_mtime_ns, p.read_bytes()) for r in runs for p in r.rglob("*")
              if p.is_file()}
    assert any(p.name == "agent.pt" for p in before)
    capsys.readouterr()
    assert main(argv) == 0
    assert " story 1: " not in capsys.readouterr().out  # nothing trained
    assert {p: (p.stat().st_mtime_ns, p.read_bytes()) for r in runs for p in r.rglob("*")
            if p.is_file()} == before


def test_a_second_compare_on_a_folder_in_use_is_refused(tmp_path, capsys):
    import fcntl

    from arm_reach.compare import LOCK
    out = tmp_path / "cmp"
    out.mkdir()
    with open(out / LOCK, "w") as f:  # as the compare already running there holds it
        f.write("4242")
        f.flush()
        fcntl.flock(f, fcntl.LOCK_EX)
        (out / "STOP").touch()
        assert main(["compare", "smoke", "--seeds", "1", "--out", str(out), "-q", *TINY]) == 2
    err = capsys.readouterr().err
    assert "is in use by another compare (process 4242)" in err, err
    assert (out / "STOP").exists()  # the first one's stop is not taken away
    assert not any(p.is_dir() for p in out.iterdir())
    assert main(["compare", "smoke", "--seeds", "1", "--out", str(out), "-q", *TINY]) == 0
    assert not (out / LOCK).exists() and not (out / "STOP").exists()


def test_a_stop_leaves_waiting_members_unbegun(tmp_path, capsys):
    """Without --lockstep, members that wait for a process when the stop comes do not start."""
    out = tmp_path / "cmp"
    out.mkdir()
    from arm_reach.compare import STOP, run_member
    todo = members("smoke", 1, ["baseline", "simplification"], ["story.count=1"])
    (out / STOP).touch()
    assert run_member(todo[0], out) == todo[0].name
    assert not (out / todo[0].name).exists()


@pytest.mark.parametrize("hidden,said", [("[8, 8]", True), ("[8]", False)])
def test_lockstep_with_deep_networks_says_that_it_is_the_slower_way(tmp_path, caplog, monkeypatch,
                                                                    hidden, said):
    from arm_reach import compare as cmp
    monkeypatch.setattr(cmp, "_run", lambda *a: None)  # what is said before any training
    todo = members("smoke", 1, ["baseline"], [f"agent.hidden={hidden}"])
    cmp.compare(todo, tmp_path / "cmp", workers=1, lockstep=True)
    assert ("--lockstep with 2 hidden layers: groups run only about 1.3" in caplog.text) is said


def test_a_member_that_fails_on_a_cluster_brings_back_its_finished_stories(tmp_path,
                                                                          monkeypatch):
    from arm_reach import distributed
    from arm_reach.config import load_config, to_dict
    from arm_reach.errors import TrainingDiverged
    from arm_reach.training import run as run_mod

    def fails_after_a_story(config, run_dir, resume=False):
        run_dir.mkdir()
        for name in ("config.yaml", "stories.csv", "checkpoint.pt"):
            (run_dir / name).write_text(f"{name} of story 1")
        raise TrainingDiverged("non-finite loss in story 2")

    monkeypatch.setattr(run_mod, "train", fails_after_a_story)
    packed, error = distributed.train_packed(to_dict(load_config("smoke")), None)
    assert error == ("diverged", "non-finite loss in story 2") and packed is not None
    distributed._unpack(packed, tmp_path / "baseline_seed0")
    assert (tmp_path / "baseline_seed0" / "checkpoint.pt").read_text() == (
        "checkpoint.pt of story 1")

    # a stop while the new copy is swapped in leaves the old one whole
    old = tmp_path / "baseline_seed0"
    real_rename = Path.rename

    def stopped_at_the_swap(self, target):
        if Path(target) == old and self.name.startswith(".baseline_seed0.") and \
                not self.name.endswith(".old"):
            raise KeyboardInterrupt
        return real_rename(self, target)
    monkeypatch.setattr(Path, "rename", stopped_at_the_swap)
    with pytest.raises(KeyboardInterrupt):
        distributed._unpack(distributed._pack(tmp_path / "baseline_seed0"), old)
    monkeypatch.setattr(Path, "rename", real_rename)
    assert (old / "checkpoint.pt").read_text() == "checkpoint.pt of story 1"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["baseline_seed0"]

    def fails_at_once(config, run_dir, resume=False):
        run_dir.mkdir()
        (run_dir / "config.yaml").write_text("begun")
        raise TrainingDiverged("non-finite loss in story 1")

    monkeypatch.setattr(run_mod, "train", fails_at_once)
    assert distributed.train_packed(to_dict(load_config("smoke")), None)[0] is None
