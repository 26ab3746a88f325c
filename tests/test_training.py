import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from conftest import assert_same_agent, without_wall

from arm_reach.cli import main
from arm_reach.config import ConfigError, EnvConfig, dump_config, load_config
from arm_reach.io import read_csv
from arm_reach.memory import ReplayMemory
from arm_reach.training import stories
from arm_reach.training.run import build_learner, train

SMOKE = load_config("smoke")


def test_story_loop_phases_routing_and_fine_tune(monkeypatch):
    """Algorithm 1 wiring: scripted outcomes in, sizes / memories / phases out."""
    cfg = load_config("smoke", ["story.reliable_successes=3", "story.fine_tune_episodes=4",
                                "story.max_episodes=50",
                                "curriculum.episode_threshold=2"])
    learner = build_learner(cfg)
    outcomes = iter([0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1])
    calls = []

    def fake_episode(lr, episode):
        calls.append((round(episode.size, 9), episode.to_main))
        return bool(next(outcomes)), 5
        yield  # a generator, as the real one is  # noqa: B901

    monkeypatch.setattr(stories, "run_episode", fake_episode)
    rows = []
    result = stories.drive(stories.run_story(learner, 1, np.array([0.1, 0.0, 0.0]),
                                             on_episode=rows.append), learner)
    s_min = cfg.curriculum.s_min
    assert [r["phase"] for r in rows[:2]] == ["init", "init"]
    assert all(size == s_min for size, _ in calls[:2])
    assert calls[2][0] > s_min  # a failure after the init phase grows the target
    assert all(to_main == (size == s_min) for size, to_main in calls)  # the routing rule
    fine = [r for r in rows if r["phase"] == "fine_tune"]
    assert len(fine) == 4 and all(r["target_size"] == s_min for r in fine)
    assert rows[-1]["phase"] == "fine_tune" and result.solved
    assert result.episodes == len(rows) and result.steps == 5 * len(rows)


def test_story_ends_unsolved_after_max_episodes(monkeypatch):
    cfg = load_config("smoke", ["story.max_episodes=7"])
    def never(lr, episode):
        return False, 3
        yield  # noqa: B901

    monkeypatch.setattr(stories, "run_episode", never)
    learner = build_learner(cfg)
    result = stories.drive(stories.run_story(learner, 1, np.array([0.1, 0.0, 0.0])), learner)
    assert (result.episodes, result.solved) == (7, False)


def test_episode_memories_and_learning_steps():
    learner = build_learner(SMOKE)
    learner.env.task.target_position = np.array([0.5, 0.5, 0.0])  # unreachable: full episodes
    agent = learner.agent.agent
    ok, n = stories.drive_steps(stories.run_episode(learner, stories.Episode(0.04, False, 0.3)),
                                agent)
    assert (ok, n) == (False, 100) and len(learner.local) == 100 and len(learner.main) == 0
    ok, n = stories.drive_steps(stories.run_episode(learner, stories.Episode(0.04, True, 0.3)),
                                agent)
    assert len(learner.local) == 200 and len(learner.main) == 100
    assert learner.main.terminal[:100].sum() == 0  # the time-limit end is not terminal


def test_exploration_schedule():
    learner = build_learner(load_config("smoke", ["agent.sigma_episodes=300"]))
    for done, sigma in ((0, 0.3), (150, 0.175), (300, 0.05), (1000, 0.05)):
        learner.episodes_done = done
        assert learner.sigma(story_episodes=7) == pytest.approx(sigma)  # the run's count only
    story = build_learner(load_config("smoke", ["agent.sigma_episodes=300",
                                                "agent.sigma_schedule=story"]))
    story.episodes_done = 1000
    for done, sigma in ((0, 0.3), (150, 0.175), (300, 0.05), (1000, 0.05)):
        assert story.sigma(story_episodes=done) == pytest.approx(sigma)  # the story's count


def test_a_story_schedule_restarts_the_noise_in_every_story(tmp_path):
    out = tmp_path / "run"
    assert main(["train", "smoke", "--out", str(out), "-q", "--set", "agent.sigma_episodes=5",
                 "--set", "agent.sigma_schedule=story"]) == 0
    eps = read_csv(out / "episodes.csv")
    by_story = {}
    for r in eps:
        by_story.setdefault(int(r["story"]), []).append(float(r["noise"]))
    assert len(by_story) >= 2
    assert max(len(n) for n in by_story.values()) > 5
    for noises in by_story.values():
        assert noises[0] == pytest.approx(0.3)  # every story starts at sigma_start
        assert all(a >= b for a, b in zip(noises, noises[1:]))
        assert all(n == pytest.approx(0.05) for n in noises[5:])


def test_the_default_schedule_falls_over_the_runs_episodes(tmp_path):
    """SPEC section 7, as every run before the story schedule existed computed it."""
    out = tmp_path / "run"
    assert main(["train", "smoke", "--out", str(out), "-q", "--set", "agent.sigma_episodes=7"]) == 0
    noises = [float(r["noise"]) for r in read_csv(out / "episodes.csv")]
    assert len({r["story"] for r in read_csv(out / "episodes.csv")}) >= 2
    expected = [max(0.05, 0.3 - 0.25 * i / 7) for i in range(len(noises))]
    assert noises == pytest.approx(expected)


def test_checking_target_sizes_changes_nothing_a_run_computes(tmp_path, monkeypatch):
    """`train` checks the target sizes before the run (drawing start poses on a stream of its
    own): the run is the one it would be without the check."""
    from arm_reach.training import run as run_mod
    config = load_config("smoke", ["story.count=1"])
    checked = train(config, tmp_path / "checked")
    monkeypatch.setattr(run_mod, "check_sizes", lambda c: None)
    unchecked = train(config, tmp_path / "unchecked")
    for name in ("episodes.csv", "stories.csv"):
        rows = [without_wall(read_csv(d / name)) for d in (checked, unchecked)]
        assert rows[0] == rows[1] and len(rows[0]) > 0
    assert_same_agent(checked / "agent.pt", unchecked / "agent.pt")


def test_train_end_to_end_writes_the_run_directory(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "smoke", "--out", str(out), "--seed", "3", "-q"]) == 0
    for name in ("config.yaml", "episodes.csv", "stories.csv", "checkpoint.pt", "agent.pt",
                 "metrics.json", "checkpoints/story_0001.pt", "checkpoints/story_0002.pt"):
        assert (out / name).is_file(), name
    assert load_config(out / "config.yaml").seed == 3
    eps, sts = read_csv(out / "episodes.csv"), read_csv(out / "stories.csv")
    assert list(eps[0]) == ["story", "episode", "target_size", "success", "steps", "phase",
                            "cum_steps", "noise"]
    assert len(sts) == 2 and int(sts[-1]["cum_steps"]) == sum(int(e["steps"]) for e in eps)
    assert sum(int(s["episodes"]) for s in sts) == len(eps)
    for col in ("train_success", "test_success"):
        assert 0.0 <= float(sts[-1][col]) <= 1.0
    assert {e["phase"] for e in eps} <= {"init", "adapt", "fine_tune"}
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["cum_steps"] == int(sts[-1]["cum_steps"])
    progress = json.loads((out / "progress.json").read_text())  # as of the last story's end
    assert (progress["story"], progress["stories"], progress["in_progress"]) == (2, 2, False)
    assert progress["cum_steps"] == metrics["cum_steps"]
    assert progress["story_steps"] == int(sts[-1]["steps"])
    assert progress["story_episodes"] == int(sts[-1]["episodes"])
    # evaluate the finished run: the table and where it went
    capsys.readouterr()
    assert main(["evaluate", str(out)]) == 0
    said = capsys.readouterr().out
    result = json.loads((out / "agent_evaluation.json").read_text())
    assert "set    targets  success  mean steps to reach" in said, said
    assert f"train  {len(result['train_per_target']):>7}  {result['train_success']:>7.3f}" in said
    assert f"written to {out / 'agent_evaluation.json'}" in said


def test_progress_json_says_how_far_the_story_in_progress_got(tmp_path, monkeypatch):
    import arm_reach.training.run as run
    monkeypatch.setattr(run, "PROGRESS_EVERY_S", 0.0)  # written after every episode
    seen, counts = [], {}

    def on_episode(r):
        counts[r["story"]] = counts.get(r["story"], 0) + 1
        p = json.loads((tmp_path / "run" / "progress.json").read_text())
        seen.append((p["story"], p["in_progress"], p["story_episodes"], p["cum_steps"]) ==
                    (r["story"], True, counts[r["story"]], r["cum_steps"]))
    train(load_config("smoke"), tmp_path / "run", on_episode=on_episode)
    assert seen and all(seen)


# two hidden layers, as the default network has: auto takes the torch update there
UPDATES = [("torch", "[16]"), ("native", "[16]"), ("auto", "[16, 16]")]


@pytest.mark.parametrize("update,hidden", UPDATES)
def test_same_seed_same_run(tmp_path, update, hidden):
    config = load_config("smoke", [f"agent.update={update}", f"agent.hidden={hidden}"])
    a, b = train(config, tmp_path / "a"), train(config, tmp_path / "b")
    assert without_wall(read_csv(a / "stories.csv")) == without_wall(read_csv(b / "stories.csv"))
    assert (a / "episodes.csv").read_text() == (b / "episodes.csv").read_text()
    assert_same_agent(a / "agent.pt", b / "agent.pt")  # networks, targets, optimisers
    wa = torch.load(a / "agent.pt", weights_only=False)["agent"]["actor"]
    assert len(wa) == 2 * (len(config.agent.hidden) + 1)  # a weight and a bias per layer
    c = train(load_config("smoke", ["seed=1", f"agent.update={update}", f"agent.hidden={hidden}"]),
              tmp_path / "c")
    assert (a / "episodes.csv").read_text() != (c / "episodes.csv").read_text()


def test_the_main_memory_carries_over_and_each_story_starts_its_local_one_from_it(tmp_path):
    """Algorithm 1 across stories, from the run's own records: R_M is never cleared, and gains
    exactly the steps of the episodes at S_min; R_L starts each story as a copy of R_M and
    gains every step of the story (memories far from full)."""
    config = load_config("smoke", ["story.count=3"])
    run = train(config, tmp_path / "run")
    stories_ = read_csv(run / "stories.csv")
    episodes = read_csv(run / "episodes.csv")
    main_before = 0
    for row in stories_:
        mine = [e for e in episodes if e["story"] == row["story"]]
        at_min = sum(int(e["steps"]) for e in mine
                     if abs(float(e["target_size"]) - config.curriculum.s_min) < 1e-9)
        assert int(row["main_memory"]) == main_before + at_min
        assert int(row["local_memory"]) == main_before + sum(int(e["steps"]) for e in mine)
        main_before = int(row["main_memory"])
    assert main_before < config.memory.capacity and main_before > 0


def test_relabel_recomputes_reward_and_terminal_for_the_current_size():
    env = EnvConfig(success_reward=10.0, step_penalty=0.001)
    mem = ReplayMemory(10, 3, 2)
    for d in (0.005, 0.02, 0.05):  # all stored as successes at a large (0.06 m) target
        mem.add(np.zeros(3), np.zeros(2), 10.0, np.zeros(3), True, d)
    b = stories.relabel(mem.sample(50, np.random.default_rng(0)), 0.02, env)
    np.testing.assert_array_equal(b.terminal, (b.distance <= 0.02).astype(np.float32))
    np.testing.assert_array_equal(b.reward, np.where(b.distance <= 0.02, 10.0, -0.001)
                                  .astype(np.float32))
    assert set(b.distance.tolist()) == {0.005, 0.02, 0.05} and b.reward.dtype == np.float32
    # one size per member, broadcast over a member-major batch
    per_member = stories.relabel(b._replace(distance=np.stack([b.distance] * 2)),
                                 np.array([[0.01], [0.1]]), env)
    assert per_member.terminal[0].sum() < per_member.terminal[1].sum() == 50


@pytest.mark.parametrize("relabel", [True, False])
def test_relabelled_batches_score_every_transition_at_one_size(tmp_path, monkeypatch, relabel):
    """memory.relabel_size reaches the update: in every mini-batch, reward +10 and terminal
    mark exactly the transitions within one radius of the target (the running episode's
    size). Without it, successes stored at larger sizes break that in some batch."""
    from arm_reach.agents import DDPG
    from arm_reach.memory import MemoryBank
    seen = []
    update, gather = DDPG.update, MemoryBank.gather

    def spy(self, batch, mask=None):
        seen.append((np.array(batch.reward).ravel(), np.array(batch.terminal).ravel(),
                     np.array(batch.distance).ravel()))
        return update(self, batch, mask)
    monkeypatch.setattr(DDPG, "update", spy)
    # the stored distances, also where the run itself does not need them
    monkeypatch.setattr(MemoryBank, "gather", lambda self, idx, distance=True: gather(
        self, idx, distance=True))
    # sizes from 0.02 to 0.15 m, and batches large enough to hold a rare success
    train(load_config("smoke", ["story.count=2", f"memory.relabel_size={str(relabel).lower()}",
                                "story.max_episodes=30", "curriculum.s_min=0.02",
                                "curriculum.s_max=0.15", "curriculum.delta_plus=0.065",
                                "agent.batch_size=128"]), tmp_path / "run")
    one_size = []
    for reward, terminal, distance in seen:
        np.testing.assert_array_equal(terminal, (reward == 10.0).astype(np.float32))
        hit, miss = distance[reward == 10.0], distance[reward != 10.0]
        one_size.append(not (len(hit) and len(miss)) or hit.max() < miss.min())
    assert len(seen) > 100
    assert all(one_size) == relabel


@pytest.mark.parametrize("update,hidden", UPDATES)
def test_resume_after_sigkill_gives_the_same_run(tmp_path, update, hidden):
    overrides = ["story.count=4", f"agent.update={update}", f"agent.hidden={hidden}"]
    ref = train(load_config("smoke", overrides), tmp_path / "ref")
    run = tmp_path / "killed"
    env = {**os.environ, "MUJOCO_GL": "disable"}
    cmd = [sys.executable, "-m", "arm_reach.cli", "train", "smoke", "--out", str(run), "-q",
           *[a for o in overrides for a in ("--set", o)]]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline:  # kill once the second story's checkpoint is down
        if (run / "checkpoints" / "story_0002.pt").exists():
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (run / "agent.pt").exists()  # killed before the end
    before = read_csv(run / "stories.csv")
    assert 1 <= len(before) < 4
    kept = torch.load(run / "checkpoint.pt", weights_only=False)["next_story"]
    assert kept >= 1  # the kill came after story 2's agent file, so story 1's checkpoint
    assert main(["train", "--resume", str(run), "-q"]) == 0
    after = read_csv(run / "stories.csv")
    assert after[:kept] == before[:kept]  # resumed, not run again: even wall_s is kept
    assert without_wall(after) == without_wall(read_csv(ref / "stories.csv"))
    assert (run / "episodes.csv").read_text() == (ref / "episodes.csv").read_text()
    assert_same_agent(run / "agent.pt", ref / "agent.pt")


@pytest.mark.parametrize("override,needle", [
    ("agent.bogus=1", "agent.bogus: unknown key"),
    ("agent.gamma=1.5", "agent.gamma: must be >= 0 and <= 1"),
    ("agent.hidden=big", "agent.hidden: expected a list of int"),
    ("agent.hidden=[]", "agent.hidden: must not be empty"),
    ("curriculum.condition=easy", "curriculum.condition: allowed are 'simplification'"),
    ("curriculum.s_max=0.001", "curriculum.s_max: must be >= curriculum.s_min"),
    ("story.max_episodes=0", "story.max_episodes: must be >= 1"),
    ("env.arm=no_such_arm", "unknown arm 'no_such_arm'"),
    ("story.end_rule=streak", "story.end_rule: allowed are 'consecutive' | 'cumulative'"),
    ("story.max_steps=0", "story.max_steps: must be >= 1"),
    ("agent.compile=yes", "agent.compile: expected bool, got 'yes'"),
])
def test_bad_config_is_refused_before_any_work(tmp_path, capsys, override, needle):
    out = tmp_path / "run"
    assert main(["train", "smoke", "--out", str(out), "--set", override]) == 2
    assert needle in capsys.readouterr().err
    assert not out.exists()


def test_missing_config_file_and_existing_run_are_refused(tmp_path, capsys):
    assert main(["train", str(tmp_path / "nope.yaml")]) == 2
    assert "no such file" in capsys.readouterr().err
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["train", "smoke", "--out", str(out)]) == 2  # a folder, but not a run's
    err = capsys.readouterr().err
    assert "it is not a run directory (no config.yaml)" in err and "--resume" not in err
    assert (out / "keep.txt").read_text() == "mine"
    (out / "config.yaml").write_text(dump_config(load_config("smoke")))  # a run's: resume it
    assert main(["train", "smoke", "--out", str(out)]) == 2
    assert "use --resume to continue it" in capsys.readouterr().err
    assert main(["train", "smoke", "--out", str(out), "--set", "seed=3"]) == 2  # another's
    err = capsys.readouterr().err
    assert "it holds a run of another config (seed: 0 there, 3 here): give a new --out" in err
    assert "use --resume" not in err
    (out / "config.yaml").write_text("seed: [\n")  # damaged: --resume is where that is said
    assert main(["train", "smoke", "--out", str(out)]) == 2
    assert "use --resume to continue it" in capsys.readouterr().err
    assert main(["evaluate", str(tmp_path / "nothing")]) == 2
    assert "nothing: no such run directory or agent file" in capsys.readouterr().err


def test_non_finite_loss_stops_and_keeps_the_last_checkpoint(tmp_path, monkeypatch, capsys):
    from arm_reach.agents import ddpg

    calls = {"n": 0}
    real = ddpg.DDPG.update

    def flaky(self, batch, mask=None):
        calls["n"] += 1
        if calls["n"] > 1500:  # well into the second story
            batch = batch._replace(reward=batch.reward * np.float32("nan"))
        return real(self, batch, mask)

    monkeypatch.setattr(ddpg.DDPG, "update", flaky)
    out = tmp_path / "run"
    assert main(["train", "smoke", "--out", str(out), "-q"]) == 3
    assert "non-finite loss" in capsys.readouterr().err
    assert (out / "checkpoint.pt").is_file() and not (out / "agent.pt").exists()
    assert len(read_csv(out / "stories.csv")) == 1


def test_a_gpu_out_of_memory_is_one_line_naming_what_sets_the_size(tmp_path, monkeypatch,
                                                                   capsys):
    """torch's OutOfMemoryError is a RuntimeError, not a MemoryError (faked: no GPU here)."""
    from arm_reach.agents import ddpg

    def oom(self, batch, mask=None):
        raise torch.OutOfMemoryError("CUDA out of memory. Tried to allocate 20.00 GiB.\n"
                                     "See documentation for Memory Management")
    monkeypatch.setattr(ddpg.DDPG, "update", oom)
    out = tmp_path / "run"
    assert main(["train", "smoke", "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert ("error: out of memory: CUDA out of memory. Tried to allocate 20.00 GiB. (on the "
            "GPU: agent.batch_size and agent.hidden") in err and "memory.capacity" not in err
    assert not out.exists()  # no story had finished: left as it was found


def test_numbers_and_booleans_as_people_write_them(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("base: smoke\nagent:\n  critic_lr: 1e-3\n  compile: False\n"
                    "memory:\n  capacity: 1e4\n")
    config = load_config(path, ["agent.actor_lr=5e-4", "story.max_steps=2.5e5"])
    assert (config.agent.critic_lr, config.agent.actor_lr) == (1e-3, 5e-4)
    assert config.memory.capacity == 10000 and config.story.max_steps == 250000
    assert config.agent.compile is False


def test_yaml_merge_keys_work_and_a_key_given_twice_does_not():
    from arm_reach.config import read_yaml
    text = "d: &d {gamma: 0.9, tau: 0.5}\nagent:\n  <<: *d\n  tau: 0.01\n"
    assert read_yaml(text)["agent"] == {"gamma": 0.9, "tau": 0.01}  # the override wins
    with pytest.raises(yaml.YAMLError, match="the key 'tau' is given twice"):
        read_yaml("agent:\n  tau: 0.1\n  tau: 0.2\n")
    for name in ("paper", "smoke", "quick"):  # what dump_config writes reads back
        config = load_config(name)
        assert load_config(read_yaml(dump_config(config))) == config


def test_overrides_of_one_mapping_merge_and_one_key_twice_is_refused():
    from arm_reach.config import ConfigError
    config = load_config("smoke", ["agent={hidden: [8], tau: 0.5}", "agent.gamma=0.9"])
    assert (config.agent.hidden, config.agent.tau, config.agent.gamma) == ((8,), 0.5, 0.9)
    assert load_config("smoke", ["agent={}", "agent.tau=0.5"]).agent.tau == 0.5  # {}: no key
    assert config.agent.batch_size == SMOKE.agent.batch_size  # the rest of agent as it was
    for twice in (["seed=1", "seed=2"], ["agent.tau=0.1", "agent={tau: 0.2}"],
                  ["layout.train={azimuths: 4}", "layout.train.azimuths=6"],
                  ["layout={train: {azimuths: 4}}", "layout.train=null"]):
        with pytest.raises(ConfigError, match="give each key once"):
            load_config("smoke", twice)


def test_train_checks_a_config_made_in_code_before_anything_is_written(tmp_path):
    """`dataclasses.replace` makes a config unchecked: `train` checks it as `load_config`
    does, and takes a path as a string too."""
    import dataclasses

    from arm_reach.config import ConfigError, RecordingConfig
    with pytest.raises(TypeError, match="config: a Config .*, got str 'smoke'"):
        train("smoke", tmp_path / "a")
    bad = [(dataclasses.replace(SMOKE, seed=-1), "seed: "),
           (dataclasses.replace(SMOKE, torch_threads=0), "torch_threads: "),
           (dataclasses.replace(SMOKE, recording=RecordingConfig(stories=(1,), every=0)),
            "recording.every: ")]
    for config, key in bad:
        with pytest.raises(ConfigError, match=f"^{re.escape(key)}"):
            train(config, str(tmp_path / "a"))
    assert not (tmp_path / "a").exists()
    for kwargs, needle in [({"stop": 5}, "stop: a function or None, got int 5"),
                           ({"on_episode": "x"}, "on_episode: a function or None"),
                           ({"run_dir": b"a"}, "run_dir: a path (a str or a pathlib.Path), got "
                            "bytes"),
                           ({"run_dir": None}, "run_dir: a path")]:
        with pytest.raises(TypeError, match=re.escape(needle)):
            train(SMOKE, **{"run_dir": tmp_path / "a", **kwargs})
    assert not (tmp_path / "a").exists() and not Path("a").exists()


def test_library_paths_read_a_leading_tilde_as_home_as_the_cli_does(tmp_path, monkeypatch):
    """`train(config, "~/run")` trains into the home folder, not into a folder named "~"."""
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    (tmp_path / "home").mkdir()
    (tmp_path / "cwd").mkdir()
    monkeypatch.chdir(tmp_path / "cwd")
    one = load_config("smoke", ["story.count=1"])
    assert train(one, "~/run") == tmp_path / "home" / "run"
    assert (tmp_path / "home" / "run" / "agent.pt").is_file()
    from arm_reach.training.evaluate import evaluate_agent
    result = evaluate_agent("~/run", out="~/e.json")
    assert result["path"] == tmp_path / "home" / "e.json" and result["path"].is_file()
    from arm_reach.resources import resolve_agent
    with pytest.raises(FileNotFoundError, match="~: a folder of runs .* e.g. .*/home/run"):
        resolve_agent("~")  # (home holds the run: the folder is read, expanded)
    assert not any((tmp_path / "cwd").iterdir())


def test_config_files_and_dicts_as_a_researcher_writes_them(tmp_path):
    from arm_reach.config import ConfigError
    (tmp_path / "empty.yaml").write_text("# nothing yet\n")
    (tmp_path / "blank_base.yaml").write_text('base: ""\n')
    (tmp_path / "typo.yaml").write_text("base: smoke\nagent:\n  gama: 0.9\n")
    (tmp_path / "child.yaml").write_text("base: typo.yaml\nseed: 3\n")
    for name, needle in [("empty", "empty.yaml: empty (no keys); write base: paper"),
                         ("blank_base", "blank_base.yaml: base: expected the name or path"),
                         ("child", "typo.yaml: agent.gama: unknown key")]:  # the file that has it
        with pytest.raises(ConfigError, match=re.escape(needle)):
            load_config(tmp_path / f"{name}.yaml")
    # a dict takes base: as a file does, and numpy numbers as Python's
    config = load_config({"base": "smoke", "agent": {"hidden": np.array([8, 8])},
                          "env": {"max_steps": np.int64(50)}})
    assert config.agent.hidden == (8, 8) and config.env.max_steps == 50
    assert config.story == load_config("smoke").story
    for args, needle in [((5,), "source: a packaged config's name, a YAML file's path or a dict, "
                                "got int"),
                         (("smoke", "seed=1"), "overrides: a list of 'key.sub=value' strings, "
                                               "got str 'seed=1'"),
                         (("smoke", [5]), "overrides: a list of")]:
        with pytest.raises(TypeError, match=re.escape(needle)):
            load_config(*args)
    assert load_config("smoke", None) == load_config("smoke")
    assert load_config("smoke", (s for s in ["seed=7"])).seed == 7  # a generator, read once


def test_packaged_configs_compose():
    paper, base = load_config("paper"), load_config("baseline")
    assert base.curriculum.condition == "baseline"
    assert base.agent == paper.agent and base.story == paper.story
    assert paper.agent.hidden == (400, 400)  # SPEC section 7, chosen on the quick protocol
    assert load_config("paper-shallow").agent.hidden == (400,)
    with pytest.raises(ConfigError, match=r"'paper-deep': no such file \(retired: paper itself "
                       r"has its \[400, 400\] now, and paper-shallow has \[400\]\)"):
        load_config("paper-deep")  # a name from older commands says where it went
    assert load_config("arm_6dof").agent.hidden == (400,)  # what the 6-DoF arm was measured on
    assert load_config("quick").story.count == 3  # the paper's first 3 stories (README)
    assert load_config("smoke").story.count < load_config("quick").story.count
    six, quick6 = load_config("arm_6dof"), load_config("quick_6dof")
    assert quick6.env == six.env and quick6.curriculum == six.curriculum
    assert quick6.story == load_config("quick").story  # quick's cut, on the 6-DoF arm
    assert Path(__file__).parent.parent.joinpath("configs", "baseline.yaml").read_text().count(
        "\n") < 6  # a composition, not a copy


def test_each_story_starts_from_the_main_memory_and_learns_from_the_local(monkeypatch):
    learner = build_learner(load_config("smoke", ["story.max_episodes=2"]))
    learner.main.add(np.ones(7), np.zeros(2), 1.0, np.ones(7), False)  # main: one transition
    for _ in range(5):
        learner.local.add(np.zeros(7), np.zeros(2), 0.0, np.zeros(7), False)  # stale local
    sampled_from = set()
    real_sample = ReplayMemory.sample

    def spy(self, n, rng):
        sampled_from.add("local" if self is learner.local else "main")
        return real_sample(self, n, rng)

    monkeypatch.setattr(ReplayMemory, "sample", spy)
    copies = []
    real_copy = ReplayMemory.copy_from
    monkeypatch.setattr(ReplayMemory, "copy_from", lambda self, other: (
        copies.append((self is learner.local, other is learner.main)), real_copy(self, other)))
    learner.env.task.target_position = np.array([0.5, 0.5, 0.0])
    stories.drive(stories.run_story(learner, 1, np.array([0.5, 0.5, 0.0])), learner)
    assert copies == [(True, True)]  # R_L <- R_M, once, at the story start
    assert sampled_from == {"local"}
    # the stale local transitions are gone: local = main's one + this story's transitions
    assert len(learner.local) == 1 + learner.cum_steps
    assert float(learner.local.reward[0]) == 1.0


def test_resume_of_a_finished_run_changes_nothing_and_a_changed_config_is_refused(tmp_path):
    from arm_reach.config import ConfigError
    run = train(SMOKE, tmp_path / "run")
    before = (run / "metrics.json").read_text()
    assert train(SMOKE, run, resume=True) == run
    assert (run / "metrics.json").read_text() == before
    with pytest.raises(ConfigError, match=re.escape(
            "config.yaml differs from the config given to resume (agent.gamma: 0.99 there, "
            "0.5 here)")):
        train(load_config("smoke", ["agent.gamma=0.5"]), run, resume=True)
    assert (run / "metrics.json").read_text() == before


def test_resume_killed_after_the_last_checkpoint_keeps_the_final_evaluation(tmp_path):
    run = train(SMOKE, tmp_path / "run")
    before = json.loads((run / "metrics.json").read_text())
    (run / "agent.pt").unlink()  # as if killed between checkpoint.pt and agent.pt
    (run / "metrics.json").unlink()
    state = torch.load(run / "checkpoint.pt", weights_only=False)
    assert state["final_eval"]["train_success"] == before["train_success"]
    state["final_eval"]["train_success"] = 0.123  # no evaluation gives it: kept, not redone
    torch.save(state, run / "checkpoint.pt")
    train(SMOKE, run, resume=True)
    after = json.loads((run / "metrics.json").read_text())
    assert after["train_success"] == 0.123
    assert after["cum_steps"] == before["cum_steps"]


def test_story_checkpoints_are_loadable_agents(tmp_path):
    from arm_reach.agents import load_agent
    run = train(SMOKE, tmp_path / "run")
    first, config = load_agent(run / "checkpoints" / "story_0001.pt")
    assert config == SMOKE
    # the last story's checkpoint is the agent the run ends with; the first is earlier
    assert_same_agent(run / "checkpoints" / "story_0002.pt", run / "agent.pt")
    last, _ = load_agent(run / "checkpoints" / "story_0002.pt")
    obs = np.random.default_rng(0).normal(size=(5, 7))
    acts = [np.stack([a.act(o) for o in obs]) for a in (first, last)]
    assert acts[0].shape == (5, 2) and not np.array_equal(*acts)


@pytest.mark.parametrize("override,needle", [
    ("story.count=73", "story.count: must be <= the 72 training targets"),
    ("agent.batch_size=6000", "agent.batch_size: must be <= memory.capacity"),
    ("recording.stories=[5]", "recording.stories: stories are 1..2"),
    ("seed=-1", "seed: must be >= 0"),
])
def test_impossible_configs_are_refused(override, needle):
    from arm_reach.config import ConfigError
    with pytest.raises(ConfigError, match=needle.replace("[", r"\[")):
        load_config("smoke", [override])


def test_the_shipped_agent_is_found_by_name(tmp_path, capsys):
    from arm_reach.training.evaluate import resolve_agent
    path = resolve_agent("arm_2dof_simplification")
    assert path.name == "arm_2dof_simplification.pt" and path.is_file()
    from arm_reach.agents import load_agent
    agent, config = load_agent(path)
    assert config.env.arm == "arm_2dof" and agent.act(np.zeros(7)).shape == (2,)
    with pytest.raises(FileNotFoundError, match="shipped agents are"):
        resolve_agent("no_such_agent")


def test_an_empty_agent_name_is_refused_not_read_as_the_current_folder(tmp_path, monkeypatch):
    from arm_reach.training.evaluate import evaluate_agent
    monkeypatch.chdir(tmp_path)  # a finished run here would be read, were '' this folder
    from arm_reach.resources import data_dir
    shipped = data_dir("agents") / "arm_2dof_simplification.pt"
    (tmp_path / "agent.pt").write_bytes(shipped.read_bytes())
    with pytest.raises(ValueError, match="'': an empty name; give a run directory"):
        evaluate_agent("", out=tmp_path / "e.json")
    assert not (tmp_path / "e.json").exists()


def test_a_run_written_before_agent_update_existed_resumes_in_torch(tmp_path):
    """Runs written before the key existed all ran the torch update; they still do, so that
    resuming one is exact (and a config that asks otherwise is refused)."""
    from arm_reach.training.rundir import load_run_config
    over = ["story.count=2", "agent.update=torch"]
    ref = train(load_config("smoke", over), tmp_path / "ref")
    run = tmp_path / "old"
    train(load_config("smoke", over), run, stop=lambda: (run / "stories.csv").is_file())
    assert len(read_csv(run / "stories.csv")) == 1 and not (run / "agent.pt").exists()
    text = (run / "config.yaml").read_text()
    assert "update: torch" in text
    (run / "config.yaml").write_text(text.replace("  update: torch\n", ""))  # as written then
    config = load_run_config(run)
    assert config.agent.update == "torch"
    with pytest.raises(ConfigError, match="agent.update: 'torch' there, 'native' here"):
        train(load_config("smoke", ["story.count=2", "agent.update=native"]), run, resume=True)
    train(config, run, resume=True)
    assert_same_agent(run / "agent.pt", ref / "agent.pt")


@pytest.mark.parametrize("condition", ["baseline", "simplification"])
def test_main_memory_of_reached_episodes_only(tmp_path, condition):
    """memory.main_episodes: reached puts into R_M exactly the episodes at S_min that reached
    the target, each whole, and nothing else."""
    out = tmp_path / "run"
    over = ["story.count=1", "memory.main_episodes=reached", f"curriculum.condition={condition}",
            "curriculum.s_min=0.06", "story.max_episodes=40", "env.action_deg=5",
            "curriculum.performance_threshold=0.5"]  # a target often reached, at S_min too
    assert main(["train", "smoke", "--out", str(out), "-q",
                 *(a for o in over for a in ("--set", o))]) == 0
    s_min = load_config("smoke", over).curriculum.s_min
    kept = [int(r["steps"]) for r in read_csv(out / "episodes.csv")
            if float(r["target_size"]) <= s_min + 1e-9 and r["success"] == "1"]
    main_memory = torch.load(out / "checkpoint.pt", weights_only=False)["main"]
    assert kept and main_memory["size"] == sum(kept)
    assert main_memory["terminal"].sum() == len(kept)  # each ends in its one terminal step
    assert int(read_csv(out / "stories.csv")[0]["main_memory"]) == sum(kept)


def test_a_base_under_the_home_folder_is_found_by_a_tilde(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    (tmp_path / "home" / "configs").mkdir(parents=True)
    (tmp_path / "home" / "configs" / "mine.yaml").write_text("base: smoke\nseed: 5\n")
    (tmp_path / "child.yaml").write_text("base: ~/configs/mine.yaml\nagent:\n  gamma: 0.9\n")
    config = load_config(tmp_path / "child.yaml")
    assert (config.seed, config.agent.gamma) == (5, 0.9)


def test_a_run_directory_given_as_a_config_is_told_how_to_resume(tmp_path):
    from arm_reach.config import ConfigError
    run = tmp_path / "run"
    run.mkdir()
    with pytest.raises(ConfigError, match="a folder, where a YAML file belongs$"):
        load_config(run)
    (run / "config.yaml").write_text("base: smoke\n")
    with pytest.raises(ConfigError, match=re.escape(
            f"a folder, where a YAML file belongs (a run directory: `arm-reach train --resume "
            f"{run}` continues it, and {run / 'config.yaml'} is its config)")):
        load_config(run)
