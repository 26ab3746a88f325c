"""Bad input, command by command: one line naming the input, a documented exit code (2: bad
input, 4: no OpenGL), no traceback, and nothing left behind."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import unstable_arm

from arm_reach.cli import main
from arm_reach.config import ConfigError, dump_config, load_config
from arm_reach.resources import data_dir

AGENTS = data_dir("agents")


def files(path):
    return sorted(p.relative_to(path) for p in path.rglob("*"))


def case(tmp_path):
    """What each case may prepare in tmp_path/in; anything new under tmp_path is left behind."""
    src = tmp_path / "in"
    src.mkdir()
    (src / "a_file").write_text("mine")
    run = src / "damaged_run"
    run.mkdir()
    (run / "config.yaml").write_text("seed: [unclosed\n")
    (src / "tab.yaml").write_text("env:\n\tarm: arm_2dof\n")
    (src / "cut_short" / "baseline_seed0").mkdir(parents=True)
    (src / "cut_short" / "baseline_seed0" / "stories.csv").write_text("story,cum_steps\n1,20\n2\n")
    (src / "bad.xml").write_text("<mujoco><worldbody>")
    (src / "base5.yaml").write_text("base: 5\n")
    (src / "nobase.yaml").write_text("base: nosuch.yaml\n")
    (src / "dirbase.yaml").write_text("base: adir.yaml\n")
    (src / "adir.yaml").mkdir()
    (src / "intkey.yaml").write_text("1: 2\nfoo: 3\n")
    (src / "latin1.yaml").write_bytes("env:\n  arm: \xe9\n".encode("latin-1"))
    # train's own outputs (ARM_CONDITION_seedN), which are not a comparison's members
    (src / "jaco_runs" / "jaco_baseline_seed0").mkdir(parents=True)
    (src / "jaco_runs" / "jaco_baseline_seed0" / "stories.csv").write_text("story,steps\n")
    # a run that lost its checkpoint.pt after two stories
    lost = src / "lost_checkpoint"
    lost.mkdir()
    (lost / "config.yaml").write_text(dump_config(load_config("smoke")))
    (lost / "stories.csv").write_text("story,steps\n1,10\n2,10\n")
    (lost / "recordings").mkdir()
    (lost / "recordings" / "story_0001.npz").write_bytes(b"PK\x03\x04 cut short")
    # a run whose checkpoint.pt is an agent file, not a resume checkpoint
    wrong = src / "agent_as_checkpoint"
    wrong.mkdir()
    (wrong / "config.yaml").write_text(dump_config(load_config(
        AGENTS / "arm_2dof_simplification.yaml", ["memory.capacity=1000"])))
    (wrong / "checkpoint.pt").write_bytes((AGENTS / "arm_2dof_simplification.pt").read_bytes())
    # comparison folders whose one run is damaged in one way each
    header = ("story,episodes,steps,cum_steps,solved,reliability,train_success,test_success,"
              "wall_s\n")
    episodes = "story,episode,target_size,success,phase\n1,1,0.04,1,learn\n"
    # and comparison folders whose rows do not add up: a finished run short of a story,
    # episodes removed, a story removed from the middle
    smoke = dump_config(load_config("smoke", ["curriculum.condition=baseline"]))  # 2 stories
    row = "1,1,10,10,1,1.0,0.5,0.5,1.0\n"
    for name, stories, eps, config, done in [
            ("no_column", "story,steps\n1,10\n", episodes, None, False),
            ("not_number", header + "1,1,10,10,1,1.0,abc,0.5,1.0\n", episodes, None, False),
            ("not_reliability", header + "1,1,10,10,1,abc,0.5,0.5,1.0\n", episodes, None, False),
            ("infinite_wall", header + "1,1,10,10,1,1.0,0.5,0.5,inf\n", episodes, None, False),
            ("half_episode", header + row, episodes.replace("1,1,0.04", "1,1.5,0.04"), None,
             False),
            ("no_episodes", header + row, None, None, False),
            ("bad_config", header + row, episodes, "seed: [\n", False),
            ("short_of_a_story", header + row, episodes, smoke, True),
            ("lost_episodes", header + "1,2,10,10,1,1.0,0.5,0.5,1.0\n", episodes, smoke, False),
            ("lost_story", header + row + "3,1,10,20,1,1.0,0.5,0.5,1.0\n",
             episodes + "3,1,0.04,1,learn\n", smoke, False)]:
        run = src / name / "baseline_seed0"
        run.mkdir(parents=True)
        (run / "stories.csv").write_text(stories)
        if eps:
            (run / "episodes.csv").write_text(eps)
        if config:
            (run / "config.yaml").write_text(config)
        if done:
            (run / "agent.pt").write_bytes(b"an agent")
    latin = src / "latin1_config" / "baseline_seed0"
    latin.mkdir(parents=True)
    (latin / "stories.csv").write_text(header + row)
    (latin / "episodes.csv").write_text(episodes)
    (latin / "config.yaml").write_bytes("seed: 0\nenv:\n  arm: \xe9\n".encode("latin-1"))
    (src / "not_finite" / "baseline_seed0").mkdir(parents=True)
    (src / "not_finite" / "baseline_seed0" / "stories.csv").write_text(
        header + "1,1,nan,10,1,1.0,0.5,0.5,1.0\n")
    (src / "not_finite" / "baseline_seed0" / "episodes.csv").write_text(episodes)
    # a comparison folder with runs of two configs
    for name, over in (("baseline_seed0", ["curriculum.condition=baseline"]),
                       ("simplification_seed0", ["env.max_steps=50"])):
        run = src / "mixed" / name
        run.mkdir(parents=True)
        (run / "stories.csv").write_text(header + "1,1,10,10,1,1.0,0.5,0.5,1.0\n")
        (run / "episodes.csv").write_text(episodes)
        (run / "config.yaml").write_text(dump_config(load_config("smoke", over)))
    # a member folder copied by hand under another seed's name
    for copied in (src / "copied" / "simplification_seed1", src / "padded" /
                   "simplification_seed00"):
        copied.mkdir(parents=True)
        (copied / "stories.csv").write_text(header + row)
        (copied / "episodes.csv").write_text(episodes)
        (copied / "config.yaml").write_text(dump_config(load_config("smoke")))  # seed 0
    # members whose stories.csv was lost after a story (checkpoint.pt is written after it)
    for name, stories in (("no_stories", None), ("no_story_rows", header)):
        run = src / name / "baseline_seed0"
        run.mkdir(parents=True)
        (run / "config.yaml").write_text(smoke)
        (run / "checkpoint.pt").write_bytes(b"a checkpoint")
        if stories:
            (run / "stories.csv").write_text(stories)
    # a run whose stories.csv is a folder
    odd = src / "csv_folder"
    (odd / "stories.csv").mkdir(parents=True)
    (odd / "config.yaml").write_text(dump_config(load_config("smoke")))
    (src / "dup.yaml").write_text("agent:\n  gamma: 0.9\n  gamma: 0.8\n")
    (src / "listkey.yaml").write_text("? [1, 2]\n: 3\n")
    (src / "junk.pt").write_text("not a torch file\n")
    zipfile.ZipFile(src / "empty.zip", "w").close()  # a zip archive, but no torch file
    (src / "d.yaml").mkdir()
    os.mkfifo(src / "fifo.json")
    (src / "dangling").symlink_to(tmp_path / "nowhere")
    (src / "elsewhere").mkdir()  # a member's folder that is a link to a folder of another name
    (src / "cmp").mkdir()
    (src / "cmp" / "baseline_seed3").symlink_to(src / "elsewhere")
    (src / "loop").symlink_to(src / "loop")
    (src / "notes").mkdir()
    (src / "notes" / "results.md").write_text("my notes on these runs\n")
    (src / "min.xml").write_text('<mujoco><worldbody><body name="a"><geom size="0.1"/></body>'
                                 "</worldbody></mujoco>")
    # a comparison whose one finished run has lost its rows
    emptied = src / "finished_empty" / "baseline_seed0"
    emptied.mkdir(parents=True)
    (emptied / "config.yaml").write_text(dump_config(load_config(
        "smoke", ["curriculum.condition=baseline"])))
    (emptied / "agent.pt").write_bytes((AGENTS / "arm_2dof_baseline.pt").read_bytes())
    (emptied / "stories.csv").write_text(header)
    (emptied / "episodes.csv").write_text(episodes.splitlines()[0] + "\n")
    # agent files with the right format tag but a damaged or mismatched content
    import torch
    agent = torch.load(AGENTS / "arm_2dof_simplification.pt", weights_only=False)
    torch.save({k: v for k, v in agent.items() if k != "obs_dim"}, src / "no_obs_dim.pt")
    torch.save({**agent, "model": {"digest": 5}}, src / "bad_model.pt")
    six = torch.load(AGENTS / "arm_6dof_simplification.pt", weights_only=False)
    torch.save({**six, "config": agent["config"]}, src / "six_as_two.pt")
    return src


CASES = [  # (argv, exit code, what the message must name)
    (["train", "smoke", "--out", "{in}/a_file"], 2, "a_file exists and is a file"),
    (["train", "--resume", "{in}/damaged_run"], 2, "config.yaml: not valid YAML"),
    (["train", "smoke", "--out", "{in}/damaged_run"], 2, "exists and is not empty"),
    (["train", "{in}/tab.yaml", "--out", "{tmp}/run"], 2,
     "tab.yaml: not valid YAML (line 2, column 1: found character '\\t' that cannot start"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "agent.device=cuda"], 2,
     "agent.device: 'cuda' but this torch has no CUDA device"),  # a CPU build (CI's)
    (["train", "smoke", "--out", "{tmp}/run", "--set", "env.arm=no_such_arm"], 2,
     "env.arm: unknown arm 'no_such_arm': allowed are ['arm_2dof', 'arm_6dof', 'jaco']"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "env.arm={tmp}/arm_2dof.xml"], 2,
     "not found: {tmp}/arm_2dof.xml (the packaged arm of that name is env.arm: arm_2dof)"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "agent.compile=yes"], 2,
     "agent.compile: expected bool, got 'yes'"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "story.end_rule=streak"], 2,
     "story.end_rule: allowed are 'consecutive' | 'cumulative', got 'streak'"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "story.count=None"], 2,
     "story.count: expected int, got 'None'; or null (written null or ~)"),
    (["report", "{in}/latin1_config"], 2, "config.yaml: not a text file in UTF-8"),
    (["report", "{in}/jaco_runs"], 2, "no run directories (baseline_seedN or "),
    (["report", "{in}/lost_checkpoint"], 2, "one run directory, not a comparison folder"),
    (["evaluate", "arm_2dof_simplification", "--out", "{in}"], 2, "--out: {in} is a directory"),
    (["evaluate", "{tmp}/no_such_run"], 2,
     "{tmp}/no_such_run: no such run directory or agent file; shipped agents are ['"),
    (["compare", "smoke", "--workers", "0", "--out", "{tmp}/cmp"], 2,
     "--workers: must be 1..1024 (processes on this machine, one a core), got 0"),
    (["compare", "smoke", "--seeds", "0", "--out", "{tmp}/cmp"], 2,
     "--seeds: must be 1..10,000 (runs per condition), got 0"),
    (["compare", "smoke", "--first-seed", "-1", "--out", "{tmp}/cmp"], 2,
     "--first-seed: must be 0..9,223,372,036,854,775,805 with --seeds 3, got -1"),
    (["compare", "smoke", "--workers", "2147483647", "--out", "{tmp}/cmp"], 2,
     "--workers: must be 1..1024"),
    (["compare", "smoke", "--first-seed", "9223372036854775807", "--seeds", "2", "--out",
      "{tmp}/cmp"], 2, "--first-seed: must be 0..9,223,372,036,854,775,806 with --seeds 2"),
    (["compare", "smoke", "--backend", "ray", "--workers", "4", "--out", "{tmp}/cmp"], 2,
     "--workers: local processes only; on --backend ray the cluster's CPUs decide"),
    (["compare", "smoke", "--conditions", "easy", "--out", "{tmp}/cmp"], 2,
     "--conditions: allowed are ['baseline', 'simplification'], each at most once, got "
     "['easy']"),
    (["compare", "smoke", "--conditions", "baseline,baseline", "--out", "{tmp}/cmp"], 2,
     "--conditions: allowed are ['baseline', 'simplification'], each at most once"),
    (["compare", "smoke", "--address", "127.0.0.1:6379", "--out", "{tmp}/cmp"], 2,
     "--address: only with --backend ray"),
    (["compare", "smoke", "--backend", "ray", "--address", "127.0.0.1:1", "--out", "{tmp}/cmp"],
     2, "--address 127.0.0.1:1: no Ray cluster answers there"),
    (["compare", "smoke", "--backend", "ray", "--out", "{tmp}/cmp"], 2,
     "--address: --backend ray needs the address of a running cluster"),
    (["report", "{tmp}/no_such_dir"], 2,
     "{tmp}/no_such_dir: no such folder; give a comparison folder"),
    (["report", "{in}/cut_short"], 2, "stories.csv: line 3 has fewer fields than the header"),
    (["video", "arm_2dof_simplification", "--story", "1", "--out", "{tmp}/v.mp4"], 2,
     "--story: only with --curriculum (it picks the recorded story)"),
    (["video", "arm_2dof_simplification", "--episodes", "10000", "--out", "{tmp}/v.mp4"], 2,
     "--episodes: must be 1..100 a target"),
    (["video", "arm_2dof_simplification", "--size", "100", "--out", "{tmp}/v.mp4"], 2,
     "--size: must be a positive multiple of 16, got 100"),  # before any rollout
    (["video", "arm_2dof_simplification", "--size", "1048576", "--out", "{tmp}/v.mp4"], 2,
     "--size: at most 4096 pixels, got 1048576"),
    (["video", "{in}/lost_checkpoint", "--curriculum", "--story", "1", "--targets", "3"], 2,
     "--targets: not with --curriculum"),
    (["layout", "smoke", "--set", "layout.train.azimuths=0"], 2,
     "layout.train.azimuths: must be >= 1 and <= 3600, got 0"),
    (["layout", "smoke", "--set", "layout.test.elevations_deg=[0,45]"], 2,
     "layout.test.elevations_deg: this arm is planar, so its targets lie in its plane; "
     "allowed is [0.0], got [0.0, 45.0]"),
    # output paths that cannot be written are refused before any work
    (["train", "smoke", "--out", "{in}/a_file/run"], 2, "--out: {in}/a_file is a file"),
    (["evaluate", "arm_2dof_simplification", "--out", "{in}/a_file/e.json"], 2,
     "--out: {in}/a_file is a file"),
    (["compare", "smoke", "--out", "{in}/a_file"], 2, "--out: {in}/a_file exists and is a file"),
    (["report", "{in}/a_file"], 2, "a_file: a file; give a comparison folder"),
    (["report", "{in}/damaged_run", "--figures", "{in}/a_file"], 2,
     "--figures: {in}/a_file exists and is a file; give a folder"),
    (["video", "arm_2dof_simplification", "--out", "{in}"], 2, "is a directory"),
    (["layout", "smoke", "--out", "{in}"], 2, "--out: {in} is a directory"),
    (["layout", "smoke", "--out", "{tmp}/fig.txt"], 2,
     "--out: a figure's file name ends in one of ["),
    (["train", "smoke", "--out", ""], 2, "--out: an empty path; give a folder"),
    (["evaluate", "arm_2dof_simplification", "--out", " "], 2, "--out: an empty path"),
    (["video", "arm_2dof_simplification", "--out", ""], 2, "--out: an empty path"),
    (["layout", "smoke", "--out", ""], 2, "--out: an empty path"),
    (["compare", "smoke", "--out", ""], 2, "--out: an empty path"),
    (["report", "{in}/damaged_run", "--figures", ""], 2, "--figures: an empty path"),
    # values that are not what a key takes
    (["train", "smoke", "--out", "{tmp}/run", "--set", "agent.hidden=[400"], 2,
     "--set 'agent.hidden=[400': the value is not valid YAML (line 1, column 5"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "curriculum.s_min=.nan"], 2,
     "curriculum.s_min: must be a finite number, got nan"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "agent.gamma=.inf"], 2,
     "agent.gamma: must be a finite number, got inf"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "memory.capacity=1e14"], 2,
     "memory.capacity: 1 run x 2 replay memories of 100,000,000,000,000 transitions need"),
    (["compare", "smoke", "--seeds", "1000000000", "--out", "{tmp}/cmp"], 2,
     "--seeds: must be 1..10,000 (runs per condition), got 1000000000"),
    (["compare", "smoke", "--out", "{tmp}/cmp", "--lockstep", "--set", "memory.capacity=1e11"],
     2, "memory.capacity: 6 runs at once x 2 replay memories of 100,000,000,000 transitions"),
    (["compare", "smoke", "--out", "{tmp}/cmp", "--workers", "2", "--set",
      "memory.capacity=1e11"], 2, "memory.capacity: 2 runs at once x 2 replay memories"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "env.arm={in}/bad.xml"], 2,
     "env.arm: {in}/bad.xml: not a valid MJCF model (XML parse error"),
    (["compare", "smoke", "--out", "{tmp}/cmp", "--set", "env.arm={in}/bad.xml"], 2,
     "env.arm: {in}/bad.xml: not a valid MJCF model"),
    (["compare", "smoke", "--out", "{tmp}/cmp", "--set", "seed=7"], 2,
     "--set seed: compare sets seed for each member; use --first-seed and --seeds"),
    (["compare", "smoke", "--out", "{tmp}/cmp", "--set", "curriculum.condition=baseline"], 2,
     "--set curriculum.condition: compare sets curriculum.condition for each member; use "
     "--conditions"),
    # a target so large that no episode could start outside it: refused before mkdir
    (["train", "smoke", "--out", "{tmp}/run", "--set", "curriculum.s_max=0.5"], 2,
     "curriculum.s_max: 0.5 m covers the whole workspace around the target at"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "curriculum.condition=baseline",
      "--set", "curriculum.s_min=0.45", "--set", "curriculum.s_max=0.5"], 2,
     "curriculum.s_min: 0.45 m covers the whole workspace"),
    (["compare", "smoke", "--out", "{tmp}/cmp", "--set", "curriculum.s_max=0.5"], 2,
     "curriculum.s_max: 0.5 m covers the whole workspace"),
    # the command line itself: one line, naming the command, no usage block
    (["train", "smoke", "--seed", "abc"], 2, "argument --seed: invalid int value: 'abc'"),
    (["train", "smoke", "--bogus"], 2, "unrecognized arguments: --bogus"),
    # no abbreviations: `--seed` is train's flag, not compare's `--seeds`
    (["compare", "smoke", "--out", "{tmp}/cmp", "--seed", "3"], 2,
     "unrecognized arguments: --seed 3"),
    (["compare", "smoke", "--out", "{tmp}/cmp", "--first", "6"], 2,
     "unrecognized arguments: --first 6"),
    (["compare", "smoke", "--backend", "dask"], 2, "argument --backend: invalid choice"),
    (["train", "--resume", ""], 2, "--resume: an empty string"),
    (["train", ""], 2, "CONFIG: an empty string"),
    (["evaluate", " "], 2, "RUN_DIR_OR_AGENT: an empty string"),
    (["report", ""], 2, "OUT_DIR: an empty string"),
    (["export", "", "--condition", "baseline", "--out", "{tmp}/a.pt"], 2,
     "OUT_DIR: an empty string"),
    (["video", "{in}/no_such_agent.pt", "--out", "{tmp}/v.mp4"], 2,
     "no such run directory or agent file"),
    (["video", "{in}/lost_checkpoint", "--curriculum", "--story", "-1", "--out", "{tmp}/v.mp4"],
     2, "--story: stories are numbered from 1, got -1"),
    (["video", "{in}/lost_checkpoint", "--curriculum", "--out", "{tmp}/v.mp4"], 2,
     "--curriculum needs --story K"),
    (["video", "arm_2dof_simplification", "--targets", "", "--out", "{tmp}/v.mp4"], 2,
     "--targets: empty"),
    # values beyond what the run can hold
    (["layout", "smoke", "--set", "layout.train.azimuths=100000000"], 2,
     "layout.train.azimuths: must be >= 1 and <= 3600"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "agent.device=cuda:x"], 2,
     "agent.device: allowed are 'cpu', 'cuda' or 'cuda:N', got 'cuda:x'"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "env.step_penalty=1e308"], 2,
     "env.step_penalty: must be >= 0 and <= 1000000.0"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "recording.stories=[1,1]"], 2,
     "recording.stories: each story at most once, got [1] twice"),
    # YAML 1.1's octal and base-60 numbers are not read as numbers
    (["train", "smoke", "--out", "{tmp}/run", "--set", "seed=010"], 2,
     "seed: expected int, got '010'"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "env.max_steps=1:40"], 2,
     "env.max_steps: expected int, got '1:40'"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "agent.actor_lr=1:40.5"], 2,
     "agent.actor_lr: expected float, got '1:40.5'"),
    (["train", "{in}/listkey.yaml", "--out", "{tmp}/run"], 2, "listkey.yaml: not valid YAML"),
    (["train", "{in}/dup.yaml", "--out", "{tmp}/run"], 2,
     "the key 'gamma' is given twice in one mapping"),
    (["train", "--resume", "{in}/csv_folder"], 2,
     "stories.csv: a folder, where a CSV file belongs"),
    (["report", "{in}/not_finite"], 2, "column 'steps': 'nan' is not a count (digits)"),
    (["report", "{in}/mixed"], 2, "simplification_seed0: run with another config than "
     "baseline_seed0 (env.max_steps: 50 here, 100 there)"),
    (["report", "{in}/copied"], 2, "simplification_seed1: its config.yaml is of condition "
     "'simplification' and seed 0, not what the folder's name says; rename it "
     "simplification_seed0"),
    (["compare", "smoke", "--seeds", "2", "--out", "{in}/copied"], 2,
     "rename it simplification_seed0, or move it out"),
    (["report", "{in}/padded"], 2, "simplification_seed00: its config.yaml is of condition "
     "'simplification' and seed 0"),
    (["report", "{in}/no_stories"], 2, "baseline_seed0/stories.csv: missing, so the run folder "
     "is damaged"),
    (["report", "{in}/no_story_rows"], 2, "baseline_seed0/stories.csv: no story, but "
     "checkpoint.pt is written only after one"),
    (["evaluate", "{in}/no_obs_dim.pt", "--out", "{tmp}/e.json"], 2,
     "no_obs_dim.pt: a damaged arm-reach agent (no 'obs_dim')"),
    (["evaluate", "{in}/bad_model.pt", "--out", "{tmp}/e.json"], 2,
     "bad_model.pt: a damaged arm-reach agent (its model entry is {{'digest': 5}}; the digest "
     "and MuJoCo version, two strings, belong there)"),
    (["evaluate", "{in}/six_as_two.pt", "--out", "{tmp}/e.json"], 2,
     "six_as_two.pt: its networks take 17 observations and give 6 actions, but its config's "
     "arm 'arm_2dof' has 7 and 2"),
    # configs that are not what a config file holds
    (["train", "{in}/base5.yaml", "--out", "{tmp}/run"], 2,
     "base5.yaml: base: expected the name or path of one config, got 5"),
    (["train", "{in}/nobase.yaml", "--out", "{tmp}/run"], 2,
     "nobase.yaml: base: config 'nosuch.yaml': no such file"),
    (["train", "{in}/dirbase.yaml", "--out", "{tmp}/run"], 2,
     "dirbase.yaml: base: {in}/adir.yaml is a folder, where a config file belongs"),
    (["train", "{in}/intkey.yaml", "--out", "{tmp}/run"], 2, "1: unknown key"),
    (["train", "{in}/latin1.yaml", "--out", "{tmp}/run"], 2,
     "latin1.yaml: not a text file in UTF-8"),
    # resuming
    (["train", "--resume", "{in}/lost_checkpoint", "--out", "{tmp}/elsewhere"], 2,
     "drop CONFIG, --seed, --set and --out"),
    (["train", "--resume", "{in}/agent_as_checkpoint"], 2,
     "checkpoint.pt: not a resume checkpoint (no story number)"),
    (["train", "--resume", "{in}/lost_checkpoint"], 2,
     "checkpoint.pt: missing, but {in}/lost_checkpoint/stories.csv holds 2 stories"),
    # a comparison folder with a damaged run
    (["report", "{in}/no_column"], 2, "stories.csv: no column 'episodes'"),
    (["report", "{in}/not_number"], 2,
     "stories.csv: line 2, column 'train_success': 'abc' is not a finite number"),
    (["report", "{in}/not_reliability"], 2,
     "stories.csv: line 2, column 'reliability': 'abc' is not a finite number"),
    (["report", "{in}/infinite_wall"], 2,
     "stories.csv: line 2, column 'wall_s': 'inf' is not a finite number"),
    (["report", "{in}/half_episode"], 2,
     "episodes.csv: line 2, column 'episode': '1.5' is not a count (digits)"),
    (["report", "{in}/no_episodes"], 2, "episodes.csv: missing"),
    (["report", "{in}/bad_config"], 2, "config.yaml: not valid YAML (line 2, column 1"),
    # values no machine, or no simulation, can run: refused before any work
    (["train", "smoke", "--out", "{tmp}/run", "--set", "memory.capacity=1000000000000000000"],
     2, "memory.capacity: 1 run x 2 replay memories of 1,000,000,000,000,000,000 "
     "transitions need"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "agent.hidden=[1000000000000]"], 2,
     "agent.hidden: networks of widths [1000000000000] (21,000,000,000,003 parameters)"),
    (["compare", "smoke", "--out", "{tmp}/cmp", "--set", "agent.hidden=[1000000000000]"], 2,
     "agent.hidden: networks of widths [1000000000000]"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "agent.batch_size=1e15", "--set",
      "memory.capacity=1e15"], 2, "agent.batch_size: networks of widths [16] (339 parameters) "
     "and mini-batches of 1,000,000,000,000,000 need at least"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "curriculum.window=1180591620717411303424"],
     2, "curriculum.window: must be a 64-bit integer (at most 9,223,372,036,854,775,807 in "
     "size), got an integer of about 22 digits"),
    # (not seed 2**53 in its place)
    (["train", "smoke", "--out", "{tmp}/run", "--set", "seed=9007199254740993.0"], 2,
     "seed: 9007199254740992.0 is written as a float, which holds every whole number exactly "
     "only below 2**53 (9,007,199,254,740,992) in size; write it as an integer"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "env.control_timestep=0.003"], 2,
     "env.control_timestep: 0.003 s is not a whole number of arm_2dof's <option timestep> "
     "0.002 s; allowed are 0.002, 0.004, 0.006, ..."),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "env.control_timestep=0"], 2,
     "env.control_timestep: must be > 0 and <= 1, got 0"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "env.action_deg=1e9"], 2,
     "env.action_deg: must be > 0 and <= 360, got 1000000000.0"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "agent.sigma_start=1e308"], 2,
     "agent.sigma_start: must be >= 0 and <= 2, got 1e+308"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "agent.device=cuda:00"], 2,
     "agent.device: allowed are 'cpu', 'cuda' or 'cuda:N', got 'cuda:00'"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "agent.device=cuda:99999999999999999999"],
     2, "agent.device: 'cuda:99999999999999999999' but this"),
    # values Python itself cannot hold or read, said as the others are
    (["layout", "smoke", "--set", "agent.actor_lr=1" + "0" * 400], 2,
     "agent.actor_lr: must be a finite number, got an integer of about 401 digits"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "memory.capacity=1" + "0" * 320], 2,
     "memory.capacity: must be a 64-bit integer (at most 9,223,372,036,854,775,807 in size), "
     "got an integer of about 321 digits"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", f"agent.hidden=[8,{2**63}]"], 2,
     "agent.hidden: must be a 64-bit integer"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "env.max_steps=1" + "0" * 310], 2,
     "env.max_steps: must be a 64-bit integer"),
    (["layout", "smoke", "--set", "seed=" + "[" * 3000 + "]" * 3000], 2,
     "the value is not valid YAML (values nested too deeply)"),
    (["layout", "smoke", "--set", "seed=1" + "0" * 5000], 2,
     "the value is not valid YAML (a value that cannot be read (Exceeds the limit"),
    (["layout", "{in}/d.yaml"], 2, "d.yaml': a folder, where a YAML file belongs"),
    # layouts with two targets on one point
    (["layout", "smoke", "--set", "layout.train.radii=[0.5,0.5]"], 2,
     "layout.train.radii: each value at most once (two rings would hold the same targets), "
     "got [0.5] twice"),
    (["layout", "arm_6dof", "--set", "layout.train.elevations_deg=[90]"], 2,
     "layout.train.elevations_deg: 90.0 is the pole, where every azimuth gives the same point"),
    # a comparison in a run's folder, and a --set that would replace compare's own settings
    (["compare", "smoke", "--out", "{in}/lost_checkpoint"], 2,
     "--out: {in}/lost_checkpoint is a run directory (it holds config.yaml and the run's "
     "files)"),
    (["compare", "smoke", "--out", "{in}/lost_checkpoint/cmp"], 2,
     "lies in the run directory"),
    (["compare", "smoke", "--out", "{tmp}/cmp", "--set", "curriculum={{condition: baseline}}"], 2,
     "--set curriculum (it sets curriculum.condition): compare sets curriculum.condition for "
     "each member; use --conditions"),
    (["compare", "smoke", "--out", "{tmp}/cmp", "--set", "curriculum=5"], 2,
     "--set curriculum (it sets curriculum.condition)"),
    # rows that do not add up
    (["report", "{in}/short_of_a_story"], 2,
     "stories.csv: holds 1 story, but the run finished all 2 (it has agent.pt)"),
    (["report", "{in}/lost_episodes"], 2,
     "episodes.csv: holds 1 episodes of story 1, but stories.csv counts 2"),
    (["report", "{in}/lost_story"], 2, "stories.csv: its stories are not 1 to 2 in order"),
    # a new run in a folder named as a comparison's member of another condition or seed,
    # which report, compare and export would refuse only after the training
    (["train", "smoke", "--out", "{tmp}/cmp/baseline_seed7"], 2,
     "--out: {tmp}/cmp/baseline_seed7 is named as a comparison's member of condition "
     "'baseline' and seed 7, but the config is of condition 'simplification' and seed 0; give "
     "--set curriculum.condition=baseline and --seed 7, or another --out"),
    (["train", "smoke", "--out", "{in}/cmp/baseline_seed3", "--seed", "2", "--set",
      "curriculum.condition=baseline"], 2, "--out: {in}/cmp/baseline_seed3 is named as a "
     "comparison's member of condition 'baseline' and seed 3, but the config is of condition "
     "'baseline' and seed 2; give --seed 3, or another --out"),
    # a folder that is not a run, and a file that is not a torch file
    (["train", "smoke", "--out", "{in}/cut_short"], 2,
     "exists and is not empty; it is not a run directory (no config.yaml)"),
    (["evaluate", "{in}/junk.pt", "--out", "{tmp}/e.json"], 2,
     "junk.pt: not an arm-reach agent: not a torch file (a zip archive), or a damaged one"),
    (["layout", "/dev/null"], 2, "config '/dev/null': not a regular file (a pipe or a "
     "device); write the config to a YAML file and give its path"),
    (["train", "{in}/fifo.json", "--out", "{tmp}/run"], 2, "fifo.json': not a regular file"),
    (["evaluate", "{in}/empty.zip", "--out", "{tmp}/e.json"], 2,
     "empty.zip: not an arm-reach agent: a zip archive, but not a torch file (it holds no "
     "data.pkl)"),
    # a --set value split by the shell at its space, or left empty by an unset variable
    (["train", "--set", "agent.hidden=[400,", "400]", "--out", "{tmp}/run"], 2,
     "the value is not valid YAML (line 1, column 6: expected the node content, but found "
     "'<stream end>'); a value with spaces must be quoted, as in --set 'agent.hidden=[400, "
     "400]'"),
    (["train", "smoke", "--set", "agent.hidden=[16,", "16]", "--out", "{tmp}/run"], 2,
     "unrecognized arguments: 16] (the end of a --set value split at a space? quote it"),
    # a key set twice, where the last would win without a word
    (["layout", "smoke", "--set", "layout.train.azimuths=4", "--set", "layout.train.azimuths=6"],
     2, "--set 'layout.train.azimuths=4' and --set 'layout.train.azimuths=6': both set "
     "layout.train.azimuths; give each key once"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "agent={{hidden: [8]}}", "--set",
      "agent.hidden=[4]"], 2, "both set agent.hidden; give each key once"),
    (["train", "smoke", "--out", "{tmp}/run", "--seed", "5", "--set", "seed=3"], 2,
     "--seed 5 and --set 'seed=3': both set seed; give one"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "base=quick"], 2,
     "--set 'base=quick': base names the config a YAML file builds on; give that config "
     "itself, as CONFIG"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "story.count="], 2,
     "--set 'story.count=': an empty value; give a value (null for none, where the key "
     "allows it)"),
    (["evaluate", "arm_2dof_simplification", "--set", "agent.hidden=[16,16]"], 2,
     "unrecognized arguments: --set agent.hidden=[16,16]; see"),  # no --set here: no hint
    # outputs that writing would replace or misname
    (["evaluate", "arm_2dof_simplification", "--out", "{tmp}/e.pt"], 2,
     "--out: the file's name must end in .json, got 'e.pt'"),
    (["layout", "smoke", "--out", "{tmp}/new/" + "b" * 246 + ".png"], 2,  # found at the write
     "--out: the file's name is 250 bytes long; at most 241 fit (its temporary name beside it, "
     "written first, adds 14 to the 255 a name may have)"),
    (["layout", "smoke", "--out", "{tmp}/" + "d" * 300 + "/t.png"], 2,  # a folder to be made
     "--out: dddddddddddddddddddddddddddddddddddddddd...: a name of 300 bytes; at most 255 fit"),
    (["evaluate", "arm_2dof_simplification", "--out", "{tmp}/.json"], 2,
     "--out: the file's name is only the suffix '.json'; give a name before it, as in "
     "agent.json"),
    (["evaluate", "arm_2dof_simplification", "--out", "{in}/fifo.json"], 2,
     "fifo.json is not a regular file or folder (a device, FIFO or socket)"),
    (["train", "smoke", "--out", "{in}/dangling"], 2,
     "--out: {in}/dangling is a link to {tmp}/nowhere, which does not exist"),
    (["layout", "smoke", "--out", "{in}/dangling/t.png"], 2,  # before the layout, not after
     "--out: {in}/dangling is a link to {tmp}/nowhere, which does not exist"),
    (["layout", "smoke", "--out", "{in}/loop/t.png"], 2,
     "--out: {in}/loop is a link to {in}/loop, which does not exist (or leads back to itself)"),
    (["compare", "smoke", "--out", "{in}/loop/cmp"], 2, "--out: {in}/loop is a link to"),
    (["compare", "smoke", "--out", "{in}/notes"], 2,  # refused before the training, not after
     "results.md: {in}/notes/results.md is not a report (it does not begin '# Comparison')"),
    (["report", "{in}/finished_empty", "--figures", "{in}/lost_checkpoint"], 2,
     "--figures: {in}/lost_checkpoint is a run directory"),
    # video input said as input even where OpenGL is missing (the tests run without it)
    (["video", "arm_2dof_simplification", "--targets", "abc", "--out", "{tmp}/v.mp4"], 2,
     "--targets: allowed are train, test, all or a count, got 'abc'"),
    (["video", "arm_2dof_simplification", "--targets", "0", "--out", "{tmp}/v.mp4"], 2,
     "--targets: a count must be >= 1, got 0"),
    (["video", "arm_2dof_simplification", "--frame-skip", "1000000000", "--out", "{tmp}/v.mp4"],
     2, "--frame-skip: must be 1..100 (control steps a frame; 100 is one frame a second), got "
     "1000000000"),
    (["video", "arm_2dof_simplification", "--frame-skip", "0"], 2, "--frame-skip: must be 1..100"),
    (["video", "{in}/lost_checkpoint", "--curriculum", "--story", "5", "--out", "{tmp}/v.mp4"],
     2, "no recording of story 5; recorded: ['story_0001']"),
    # arms: the key and the file named
    (["train", "smoke", "--out", "{tmp}/run", "--set", "env.arm={in}/min.xml"], 2,
     "env.arm: {in}/min.xml: the MJCF model lacks the body 'target_body'"),
    (["train", "smoke", "--out", "{tmp}/run", "--set", "env.arm=ARM_2DOF"], 2,
     "env.arm: unknown arm 'ARM_2DOF': allowed are"),
    # paths that are not a run, said as what they are
    (["train", "--resume", "{in}/lost_checkpoint/config.yaml"], 2,
     "config.yaml: a file, not a run directory; give the folder that holds it"),
    (["train", "--resume", "{tmp}/no_such_run"], 2,
     "no_such_run: no such folder; give a run directory"),
    (["evaluate", "{in}/finished_empty"], 2, "finished_empty: a folder of runs (a "
     "comparison's?), not a run directory; give one of its runs, e.g. "
     "{in}/finished_empty/baseline_seed0"),
    # a finished run whose rows were lost: refused before any work, by every command
    (["compare", "smoke", "--seeds", "2", "--conditions", "baseline", "--out",
      "{in}/finished_empty"], 2, "stories.csv: holds 0 stories, but the run finished all 2"),
    (["export", "{in}/finished_empty", "--condition", "baseline", "--out", "{tmp}/a.pt"], 2,
     "stories.csv: holds 0 stories, but the run finished all 2"),
    (["train", "--resume", "{in}/finished_empty/baseline_seed0"], 2,
     "stories.csv: holds 0 stories, but the run finished all 2"),
]


@pytest.mark.parametrize("argv,code,needle", CASES, ids=[" ".join(c[0][:2]) + f" {i}"
                                                        for i, c in enumerate(CASES)])
def test_bad_input_gives_one_line_and_leaves_nothing(tmp_path, capsys, monkeypatch, argv, code,
                                                    needle):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    src = case(tmp_path)
    before = files(tmp_path)
    argv = [a.format(tmp=tmp_path, **{"in": src}) for a in argv]
    got = main(argv)
    err = capsys.readouterr().err.strip()
    assert got == code
    needle = needle.format(tmp=tmp_path, **{"in": src})
    assert len(err.splitlines()) == 1 and needle in err, err  # one line, never glued to a bar
    assert err.startswith(f"arm-reach {argv[0]}: error:")
    assert "Traceback" not in err
    assert files(tmp_path) == before  # nothing left behind
    assert (src / "a_file").read_text() == "mine"


def test_a_tilde_after_an_equals_sign_means_home_as_the_shell_would_have_it(tmp_path,
                                                                           monkeypatch):
    """`--out=~/x`: the shell leaves that "~" alone; a folder named "~" is never meant."""
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    (tmp_path / "home").mkdir()
    (tmp_path / "cwd").mkdir()
    monkeypatch.chdir(tmp_path / "cwd")
    assert main(["layout", "smoke", "--out=~/targets.png"]) == 0
    assert (tmp_path / "home" / "targets.png").is_file()
    assert not any((tmp_path / "cwd").iterdir())


def test_the_hint_to_quote_a_set_value_is_given_where_the_shell_split_it():
    from arm_reach.config import ConfigError, parse_override
    with pytest.raises(ConfigError, match="a value with spaces must be quoted"):
        parse_override("agent.hidden=[400,")  # what the shell leaves of [400, 400]
    with pytest.raises(ConfigError) as e:
        parse_override("agent.hidden=[400, 400")  # quoted, but not closed
    assert "expected ',' or ']'" in str(e.value) and "quoted" not in str(e.value)
    with pytest.raises(ConfigError) as e:
        parse_override("agent.hidden=[400,,400]")  # closed: nothing was split at a space
    assert "not valid YAML" in str(e.value) and "quoted" not in str(e.value)
    for key in (".seed", "agent..hidden", "agent. "):
        with pytest.raises(ConfigError) as e:
            parse_override(f"{key}=1")
        assert str(e.value) == (f"--set '{key}=1': the key {key.strip()!r} has an empty part; "
                                "expected key.sub=value, as in --set story.count=3")


def test_a_mujoco_gl_value_that_mujoco_refuses_is_one_line_for_a_video(tmp_path):
    """For `video`; the commands that never render set MUJOCO_GL themselves."""
    env = {**os.environ, "MUJOCO_GL": "glx"}
    proc = subprocess.run([sys.executable, "-m", "arm_reach.cli", "video",
                           "arm_2dof_simplification", "--out", str(tmp_path / "x.mp4")], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 4, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "MUJOCO_GL" in proc.stderr
    assert not (tmp_path / "x.mp4").exists()
    proc = subprocess.run([sys.executable, "-m", "arm_reach.cli", "layout", "smoke", "--out",
                           str(tmp_path / "t.png")], env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_an_arm_under_the_home_folder_is_found_by_a_tilde(tmp_path, monkeypatch, capsys):
    """`--set env.arm=~/arms/a.xml`: no shell expands that "~" (it follows `=`)."""
    from arm_reach.resources import data_dir
    (tmp_path / "arms").mkdir()
    (tmp_path / "arms" / "a.xml").write_bytes((data_dir("assets") / "arm_2dof.xml").read_bytes())
    monkeypatch.setenv("HOME", str(tmp_path))
    png = tmp_path / "targets.png"
    assert main(["layout", "smoke", "--set", "env.arm=~/arms/a.xml", "--out", str(png)]) == 0
    assert png.stat().st_size > 0


def test_a_mujoco_gl_set_for_videos_cannot_break_a_command_that_does_not_render(tmp_path):
    """MUJOCO_GL=egl on a machine without a usable EGL: dm_control's import fails, but only
    `video` renders; the other commands run without OpenGL whatever MUJOCO_GL says."""
    png = tmp_path / "targets.png"
    broken = {"MUJOCO_GL": "egl", "__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent.json",
              "EGL_PLATFORM": "device"}
    proc = subprocess.run([sys.executable, "-m", "arm_reach.cli", "layout", "smoke", "--out",
                           str(png)], env={**os.environ, **broken}, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert png.stat().st_size > 0


def test_a_file_name_the_locale_cannot_print_does_not_fail_the_finished_work(tmp_path):
    """A name of bytes that are not UTF-8 (made on another system), printed to a stdout that
    would refuse it: the figure is written, and so is the line that says where."""
    png = Path(os.fsdecode(bytes(tmp_path) + b"/fig\xff.png"))
    proc = subprocess.run([sys.executable, "-m", "arm_reach.cli", "layout", "smoke", "--out",
                           png], env={**os.environ, "PYTHONIOENCODING": "utf-8",
                                      "MUJOCO_GL": "disable"},
                          capture_output=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert png.stat().st_size > 0
    assert b"figure written to " in proc.stdout and b"fig\\udcff.png" in proc.stdout


def _processes():
    """(pid, the fields of /proc/PID/stat after its name) of every process (Linux)."""
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            yield int(stat.parent.name), stat.read_text().rpartition(")")[2].split()
        except OSError:  # it ended while being read
            continue


def _group_alive(pgid: int) -> bool:
    """Whether a process of group `pgid` still runs (a zombie, waiting for its reaper, does
    not: fields 3 and 5 of stat)."""
    return any(int(f[2]) == pgid and f[0] != "Z" for _, f in _processes())


def _interrupt(cmd, wait_for, timeout=120, sigterm=False):
    """Start `cmd`, wait until `wait_for()` holds, Ctrl-C its process group (or, `sigterm`,
    send SIGTERM to the command's own process alone, as `kill PID` does); its result, and
    whether any process of its group outlived it by more than a few seconds."""
    import signal
    import time
    # a suite started in the background (`cmd &`) inherits SIGINT ignored, and so would the
    # command, which would then never see the Ctrl-C: give it the default, as a terminal does
    proc = subprocess.Popen([sys.executable, "-m", "arm_reach.cli", *cmd],
                            env={**os.environ, "MUJOCO_GL": "disable"}, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + timeout
    while time.time() < deadline and not wait_for() and proc.poll() is None:
        time.sleep(0.05)
    if sigterm:
        os.kill(proc.pid, signal.SIGTERM)
    else:
        os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:  # it did not stop: leave nothing of it running
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    for _ in range(100):  # workers may take a moment to see the signal
        if not _group_alive(proc.pid):
            break
        time.sleep(0.1)
    lingering = _group_alive(proc.pid)
    if lingering:
        os.killpg(proc.pid, signal.SIGKILL)
    return proc.returncode, err, lingering


def test_a_folder_named_as_a_packaged_config_does_not_hide_it(tmp_path, monkeypatch):
    """`compare quick --out quick` run again, to resume, finds the packaged config."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "smoke").mkdir()
    assert load_config("smoke") == load_config(data_dir("configs") / "smoke.yaml")


def test_a_comparison_folder_may_hold_a_config_of_its_own(tmp_path):
    from arm_reach.compare import check_not_in_a_run
    (tmp_path / "exp").mkdir()
    (tmp_path / "exp" / "config.yaml").write_text(dump_config(load_config("smoke")))
    check_not_in_a_run(tmp_path / "exp")  # not a run: it holds no run's files
    (tmp_path / "exp" / "stories.csv").write_text("story\n")
    with pytest.raises(ValueError, match="is a run directory"):
        check_not_in_a_run(tmp_path / "exp")
    with pytest.raises(ValueError, match="lies in the run directory"):
        check_not_in_a_run(tmp_path / "exp" / "cmp")


def test_a_value_that_yaml_aliases_make_huge_is_shown_cut_short(tmp_path, capsys):
    ten = lambda x: "[" + ", ".join([x] * 10) + "]"  # noqa: E731
    (tmp_path / "bomb.yaml").write_text(  # 10**5 ones from a few hundred bytes
        f"seed: [&a {ten('1')}, &b {ten('*a')}, &c {ten('*b')}, &d {ten('*c')}, {ten('*d')}]\n")
    assert main(["layout", str(tmp_path / "bomb.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"arm-reach layout: error: {tmp_path / 'bomb.yaml'}: seed: expected "
                          "int, got [[1, 1,"), err
    assert len(err) < 400 + len(str(tmp_path)), len(err)


def test_a_bad_value_names_the_file_of_the_chain_that_set_it(tmp_path, capsys):
    """An unknown key names its file; a bad value did not, though it may come from a base
    three files down. The file named is the one whose value won: a child over its base, and
    --set over both (its message names --set's key)."""
    (tmp_path / "neg.yaml").write_text("base: smoke\nseed: -1\nagent:\n  gamma: 2.0\n")
    (tmp_path / "child.yaml").write_text("base: neg.yaml\nagent:\n  gamma: 0.9\n")
    assert main(["layout", str(tmp_path / "child.yaml")]) == 2
    assert capsys.readouterr().err == (f"arm-reach layout: error: {tmp_path / 'neg.yaml'}: seed: "
                                       "must be >= 0, got -1\n")
    (tmp_path / "child.yaml").write_text("base: neg.yaml\nseed: 3\nagent:\n  gamma: 3.0\n")
    assert main(["layout", str(tmp_path / "child.yaml")]) == 2
    assert capsys.readouterr().err.startswith(
        f"arm-reach layout: error: {tmp_path / 'child.yaml'}: agent.gamma: ")
    assert main(["layout", str(tmp_path / "child.yaml"), "--set", "agent.gamma=4.0"]) == 2
    assert capsys.readouterr().err.startswith("arm-reach layout: error: agent.gamma: ")
    # a key whose error names another key is the file's only if the file set both
    (tmp_path / "small.yaml").write_text("base: smoke\nmemory:\n  capacity: 8\n")
    with pytest.raises(ConfigError) as e:
        load_config(tmp_path / "small.yaml")
    assert str(e.value).startswith("agent.batch_size: must be <= memory.capacity (8)")
    (tmp_path / "small.yaml").write_text("base: smoke\nmemory:\n  capacity: 8\nagent:\n"
                                         "  batch_size: 9\n")
    with pytest.raises(ConfigError) as e:
        load_config(tmp_path / "small.yaml")
    assert str(e.value).startswith(f"{tmp_path / 'small.yaml'}: agent.batch_size: must be <=")
    for source, sets in (({"base": "smoke", "story": {"count": 0}}, []),  # a dict names itself
                         ("smoke", ["agent=5"])):                       # and --set a section
        with pytest.raises(ConfigError) as e:
            load_config(source, sets)
        assert not str(e.value).startswith("/"), str(e.value)
    # an entry of a list, and a key whose error names a value that looks like a key
    (tmp_path / "list.yaml").write_text("base: smoke\nagent:\n  hidden: [a]\n")
    (tmp_path / "date.yaml").write_text("base: smoke\nseed: 2024-01-01\n")
    (tmp_path / "text.yaml").write_text("base: smoke\nseed: agent.x\n")
    for name, said in (("list.yaml", "agent.hidden[0]: expected int"),
                       ("date.yaml", "seed: expected int, got datetime.date(2024, 1, 1)"),
                       ("text.yaml", "seed: expected int, got 'agent.x'")):
        with pytest.raises(ConfigError) as e:
            load_config(tmp_path / name)
        assert str(e.value).startswith(f"{tmp_path / name}: {said}"), str(e.value)
    # a --set under a key a file set replaces that key: the file is not blamed for it
    for key in ("seed.x", "agent.hidden.x"):
        with pytest.raises(ConfigError) as e:
            load_config("smoke", [f"{key}=1"])
        assert str(e.value).startswith(f"{key.rsplit('.', 1)[0]}: expected"), str(e.value)
    (tmp_path / "paper").mkdir()  # a folder beside does not hide the packaged config
    (tmp_path / "mine.yaml").write_text("base: paper\nseed: 4\n")
    assert load_config(tmp_path / "mine.yaml") == load_config("paper", ["seed=4"])


@pytest.mark.parametrize("early", [True, False])
def test_ctrl_c_in_train_names_the_run_to_resume(tmp_path, early):
    run = tmp_path / "run"
    import time
    t0 = time.time()  # early: once Python is up (its SIGINT handler), before the run exists
    code, err, _ = _interrupt(["train", "smoke", "--out", str(run), "-q"],
                              (lambda: time.time() - t0 > 1.0) if early else
                              (lambda: (run / "config.yaml").exists()))
    # (Ctrl-C while Python is still importing can end it by the signal itself: -2)
    assert code == 130 or (early and code == -2), err
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert len(lines) == 1 and "RUN_DIR" not in err and "Traceback" not in err, err
    if (run / "config.yaml").exists():
        assert f"arm-reach train --resume {run}" in err
        assert main(["train", "--resume", str(run), "-q"]) == 0  # and the resume works
    else:
        assert "nothing to resume" in err


def test_ctrl_c_stops_a_local_compare(tmp_path):
    out = tmp_path / "cmp"
    code, err, lingering = _interrupt(["compare", "smoke", "--seeds", "2", "--out", str(out),
                                       "-q"], lambda: any(out.glob("*/config.yaml")))
    assert code == 130 and not lingering, err  # its worker processes stop with it
    assert "Traceback" not in err and "the same compare command again resumes" in err


def test_sigterm_stops_train_as_ctrl_c_does(tmp_path):
    run = tmp_path / "run"
    code, err, _ = _interrupt(["train", "smoke", "--out", str(run), "-q"],
                              lambda: (run / "config.yaml").exists(), sigterm=True)
    assert code == 143, err
    assert "Traceback" not in err and "terminated (SIGTERM)" in err, err
    assert f"arm-reach train --resume {run}" in err
    assert main(["train", "--resume", str(run), "-q"]) == 0


def test_sigterm_to_compare_alone_stops_its_workers(tmp_path):
    """A scheduler (or `kill PID`) may signal the command's process only: the workers, which
    would otherwise train on for hours, stop with it."""
    out = tmp_path / "cmp"
    long = ["--set", "story.reliable_successes=1000", "--set", "story.max_episodes=100000"]
    code, err, lingering = _interrupt(["compare", "smoke", "--seeds", "2", "--out", str(out),
                                       "-q", *long],
                                      lambda: any(out.glob("*/config.yaml")), sigterm=True)
    assert code == 143 and not lingering, err
    assert "Traceback" not in err and "terminated (SIGTERM)" in err, err
    assert "the same compare command again resumes" in err


def _workers_of(pid):
    """The multiprocessing workers that process `pid` spawned (field 4 of stat: the parent)."""
    found = []
    for child, fields in _processes():
        try:
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
        except OSError:  # gone meanwhile
            continue
        if int(fields[1]) == pid and b"spawn_main" in cmdline:
            found.append(child)
    return found


def test_a_compare_worker_killed_from_outside_is_one_line(tmp_path):
    """The kernel's OOM killer (here a kill -9) takes a worker: the command says so and what
    is kept, stops the other worker, and gives no traceback."""
    import signal
    import time
    out = tmp_path / "cmp"
    long = ["--set", "story.reliable_successes=1000", "--set", "story.max_episodes=100000"]
    proc = subprocess.Popen([sys.executable, "-m", "arm_reach.cli", "compare", "smoke",
                             "--seeds", "2", "--out", str(out), "-q", *long],
                            env={**os.environ, "MUJOCO_GL": "disable"}, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not list(out.glob("*/config.yaml")):
            time.sleep(0.05)
        workers = _workers_of(proc.pid)
        assert workers, "no worker process found"
        os.kill(workers[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 1, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "worker process died" in err and "the same command resumes" in err, err
    for _ in range(100):
        if not _group_alive(proc.pid):
            break
        time.sleep(0.1)
    assert not _group_alive(proc.pid)


def test_a_run_that_another_process_trains_is_not_trained_twice(tmp_path):
    """A requeued job's resume beside the first (or train --resume of a compare's member):
    refused in one line, and the first process's run is left to it."""
    import signal
    import time
    run = tmp_path / "run"
    long = ["--set", "story.reliable_successes=1000", "--set", "story.max_episodes=100000"]
    proc = subprocess.Popen([sys.executable, "-m", "arm_reach.cli", "train", "smoke", "--out",
                             str(run), "-q", *long], env={**os.environ, "MUJOCO_GL": "disable"},
                            start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not (run / "progress.json").exists():
            time.sleep(0.05)
        before = files(run)
        # (without the lock it would train on for hours: a timeout, not a hang)
        second = subprocess.run([sys.executable, "-m", "arm_reach.cli", "train", "--resume",
                                 str(run), "-q"], env={**os.environ, "MUJOCO_GL": "disable"},
                                capture_output=True, text=True, timeout=120)
        assert proc.poll() is None  # the first one trains on
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    err = second.stderr
    assert second.returncode == 2, err
    assert "is in use" in err and str(run) in err and len(err.strip().splitlines()) == 1, err
    assert set(before) <= set(files(run))
    from arm_reach.io import run_lock
    with run_lock(run):  # free once that process is gone
        pass


def test_a_run_begun_by_another_process_is_never_cleaned_up_as_unbegun(tmp_path):
    """Two `train --out X` started together: the one refused must not remove the files of
    the one that got there first (they hold only config.yaml until a story ends)."""
    from arm_reach.errors import RunInUseError
    from arm_reach.io import drop_unbegun, run_lock
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text("seed: 0\n")
    with run_lock(run):  # (flock: another open of the folder conflicts, in one process too)
        assert not drop_unbegun(run)
        with pytest.raises(RunInUseError, match="is in use"):
            with run_lock(run):
                pass
    assert (run / "config.yaml").is_file()
    assert drop_unbegun(run) and not run.exists()


def test_no_cxx_compiler_for_torch_compile_fails_before_any_work(tmp_path, capsys):
    from torch._inductor import config as inductor
    run = tmp_path / "run"
    with inductor.patch({"cpp.cxx": ("/no/such/g++",)}):  # (torch's own way to set it)
        assert main(["train", "smoke", "--set", "agent.update=torch", "--set",
                     "agent.compile=true", "--out", str(run)]) == 4
    err = capsys.readouterr().err
    assert "agent.compile" in err and "g++" in err and "agent.compile: false" in err, err
    assert not run.exists()


def test_torch_compile_without_triton_for_a_gpu_is_one_error_naming_the_way_out(monkeypatch):
    """Checked before any work on a CUDA device (no GPU here: Triton's probe is faked), and
    said the same way if torch.compile still fails for it at the first update."""
    import torch._dynamo.exc as dynamo_exc
    import torch._inductor.exc as inductor_exc
    import torch.utils._triton

    from arm_reach.agents import ddpg
    from arm_reach.errors import NativeBuildError
    monkeypatch.setattr(torch.utils._triton, "has_triton_package", lambda: False)
    with pytest.raises(NativeBuildError, match="agent.compile: true on agent.device 'cuda', "
                       "but torch.compile finds no Triton .* set agent.compile: false"):
        ddpg.check_compile("cuda")
    ddpg.check_compile("cpu")  # the CPU's compiled update needs no Triton
    failed = dynamo_exc.BackendCompilerFailed("inductor", inductor_exc.TritonMissing(None), None)
    assert isinstance(ddpg._cxx_failed(failed), inductor_exc.TritonMissing)
    assert ddpg._cxx_failed(dynamo_exc.BackendCompilerFailed(
        "inductor", ValueError("a bug of the compiled code"), None)) is None


def test_a_cxx_compiler_that_fails_at_the_first_update_leaves_nothing(tmp_path):
    """One that answers --version but cannot build: torch.compile fails seconds in, at the
    first update; the run folder goes, as no story had finished."""
    fake = tmp_path / "fake-g++"
    fake.write_text('#!/bin/sh\n[ "$1" = --version ] && echo "g++ 12" && exit 0\n'
                    'echo "cannot build" >&2; exit 1\n')
    fake.chmod(0o755)
    run = tmp_path / "run"
    out = subprocess.run([sys.executable, "-m", "arm_reach.cli", "train", "smoke", "--set",
                          "agent.update=torch", "--set", "agent.compile=true", "--out", str(run),
                          "-q"], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "MUJOCO_GL": "disable", "CXX": str(fake),
                              "TORCHINDUCTOR_CACHE_DIR": str(tmp_path / "inductor")})
    assert out.returncode == 4, out.stderr
    assert "Traceback" not in out.stderr and "agent.compile: false" in out.stderr, out.stderr
    assert "no story had finished" in out.stderr
    assert not run.exists()


def test_evaluating_a_shipped_agent_writes_to_the_current_folder(tmp_path, monkeypatch, capsys):
    """Never into the package's own agents/ folder (site-packages, for an installed wheel)."""
    import shutil

    from arm_reach import resources
    from arm_reach.config import load_config
    from arm_reach.training import evaluate
    from arm_reach.training.run import train
    run = train(load_config("smoke", ["story.count=1", "story.max_episodes=2"]), tmp_path / "r")
    shipped = tmp_path / "package" / "agents"
    shipped.mkdir(parents=True)
    shutil.copy(run / "agent.pt", shipped / "tiny.pt")
    real = resources.data_dir
    for module in (evaluate, resources):
        monkeypatch.setattr(module, "data_dir",
                            lambda name: shipped if name == "agents" else real(name))
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    assert main(["evaluate", "tiny"]) == 0
    assert (cwd / "tiny_evaluation.json").is_file()
    assert sorted(p.name for p in shipped.iterdir()) == ["tiny.pt"]
    assert "evaluating" in capsys.readouterr().err  # its progress, episodes finished


def test_train_shows_progress_within_a_story(tmp_path, capsys):
    assert main(["train", "smoke", "--out", str(tmp_path / "r"), "--set", "story.count=1"]) == 0
    err = capsys.readouterr().err
    assert "episode" in err and "0/1" in err  # a bar over the story's episodes, and the stories


def test_a_run_that_diverges_in_its_first_story_leaves_no_folder_to_trip_over(tmp_path, capsys):
    """Nothing finished, so nothing to resume: the folder this command made is removed, and
    the same command (with sane rates) can run again."""
    out = tmp_path / "run"
    argv = ["train", "smoke", "--out", str(out), "-q", "--set", "story.count=1"]
    assert main([*argv, "--set", "agent.actor_lr=1e30", "--set", "agent.critic_lr=1e30"]) == 3
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "non-finite loss" in err, err
    assert "no story had finished" in err and "left as it was found" in err
    assert not out.exists()
    # an empty folder given as --out stays, empty
    out.mkdir()
    assert main([*argv, "--set", "agent.actor_lr=1e30", "--set", "agent.critic_lr=1e30"]) == 3
    assert out.is_dir() and not any(out.iterdir())
    capsys.readouterr()
    assert main(argv) == 0  # and the same command with sane rates runs into it


def test_resuming_after_the_story_count_was_edited_is_refused(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "smoke", "--out", str(run), "-q", "--set", "story.count=2"]) == 0
    (run / "agent.pt").unlink()  # as if killed before the end
    config = run / "config.yaml"
    config.write_text(config.read_text().replace("count: 2", "count: 1"))
    capsys.readouterr()
    assert main(["train", "--resume", str(run), "-q", "-v"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "written after story 2" in err and "gives 1 stories" in err, err


def test_networks_that_cannot_be_allocated_are_one_line(tmp_path, capsys, monkeypatch):
    """Where the up-front estimate passes but torch still cannot allocate (a memory limit, a
    loaded machine): one line naming agent.hidden, not memory.capacity, and no folder."""
    from arm_reach.agents import ddpg

    def no_memory(*_):
        raise RuntimeError("[enforce fail at alloc_cpu.cpp:127] err == 0. DefaultCPUAllocator: "
                           "can't allocate memory: you tried to allocate 3600000000 bytes.\n"
                           "frame #0: ...")
    monkeypatch.setattr(ddpg.DDPG, "_init_networks", no_memory)
    out = tmp_path / "run"
    assert main(["train", "smoke", "--out", str(out), "--set", "agent.hidden=[4096]"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "out of memory: " in err and "can't allocate memory" in err
    assert "(agent.hidden [4096]: networks of" in err and "memory.capacity" not in err
    assert not out.exists()


def test_mujoco_out_of_memory_is_not_called_an_invalid_model(tmp_path, capsys, monkeypatch):
    from arm_reach.env.physics import ArmPhysics

    def no_memory(*_, **__):
        raise ValueError("Error: engine error: Could not allocate memory")
    monkeypatch.setattr(ArmPhysics, "from_xml_path", no_memory)
    out = tmp_path / "run"
    assert main(["train", "smoke", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "out of memory: MuJoCo could not allocate memory for the model" in err
    assert "not a valid MJCF model" not in err and "memory.capacity" not in err
    assert not out.exists()


@pytest.mark.parametrize("command", ["train", "compare"])
def test_more_evaluation_targets_than_memory_holds_are_refused_up_front(tmp_path, capsys,
                                                                        monkeypatch, command):
    """One environment per evaluated target: a layout of more than the machine's memory is
    refused before any environment is built (here a machine of 64 MiB)."""
    from arm_reach.training import run
    monkeypatch.setattr(run, "physical_memory", lambda: 64 * 2**20)
    out = tmp_path / "out"
    argv = [command, "smoke", "--out", str(out), "--set", "layout.train.azimuths=720"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert ("layout.train: 2,880 targets (4 radii x 720 azimuths x 1 elevations), and "
            "evaluation holds one environment of arm arm_2dof per target evaluated") in err
    assert "or evaluation.train: false" in err and not out.exists()
    # with the training targets not evaluated, the same layout is no longer refused
    run.check_memory(load_config("smoke", ["layout.train.azimuths=720",
                                           "evaluation.train=false"]))


def test_a_cuda_index_past_the_devices_is_refused(tmp_path, capsys, monkeypatch):
    import torch
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)
    out = tmp_path / "run"
    assert main(["train", "smoke", "--out", str(out), "--set", "agent.device=cuda:1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("arm-reach train: error: agent.device: 'cuda:1' but this machine has 1 CUDA "
                   "device; allowed here: 'cpu', 'cuda' or cuda:0")
    assert not out.exists()


@pytest.mark.parametrize("argv", [
    ["train", "smoke"],
    ["compare", "smoke", "--seeds", "1", "--conditions", "baseline", "--workers", "1"],
    ["compare", "smoke", "--seeds", "2", "--lockstep", "--workers", "1"],
], ids=["train", "compare", "compare --lockstep"])
def test_an_unstable_simulation_stops_in_one_line_and_leaves_nothing(tmp_path, capsys, argv):
    arm = unstable_arm(tmp_path)
    before = files(tmp_path)
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out), "-q", "--set", f"env.arm={arm}"]) == 3
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err  # MuJoCo's own warning is in it, not beside it
    assert err.startswith(f"arm-reach {argv[0]}: training stopped: "), err
    assert "the simulation went unstable" in err and "mjWARN_BADQACC" in err, err
    if argv[0] == "compare":
        assert "baseline_seed0: the simulation went unstable" in err  # the member, by name
    assert ("left as it was found" if argv[0] == "train" else "nothing was kept") in err
    assert files(tmp_path) == before and not out.exists()


def test_an_agent_whose_arm_went_unstable_since_its_run_is_one_error(tmp_path, capsys):
    """evaluate: the arm's model file edited since the run (a servo now too stiff) is refused
    by the model digest the agent file holds (exit 2); an agent file from before the digest
    meets the unstable simulation, said as train says it, in one line, exit 3. No file
    written either way."""
    import torch

    from arm_reach.resources import data_dir
    arm, run = tmp_path / "arm.xml", tmp_path / "run"
    arm.write_text((data_dir("assets") / "arm_2dof.xml").read_text())
    assert main(["train", "smoke", "--out", str(run), "-q", "--set", f"env.arm={arm}",
                 "--set", "story.count=1"]) == 0
    arm.write_text(unstable_arm(tmp_path).read_text())
    capsys.readouterr()
    assert main(["evaluate", str(run), "--out", str(tmp_path / "e.json")]) == 2
    assert f"the model {arm} is not the one {run / 'agent.pt'} was trained on" in (
        capsys.readouterr().err)
    state = torch.load(run / "agent.pt", weights_only=True)
    del state["model"]  # as agent files were written before session 24
    torch.save(state, run / "agent.pt")
    assert main(["evaluate", str(run), "--out", str(tmp_path / "e.json")]) == 3
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("arm-reach evaluate: error: the simulation went unstable"), err
    assert err.count("went unstable") == 1 and "MuJoCo warned: mjWARN_BADQACC" in err, err
    assert not (tmp_path / "e.json").exists()


def test_an_unstable_run_says_one_line_on_the_real_stderr(tmp_path):
    """As a user's shell shows it: MuJoCo's own warning (logged through absl) is not printed
    beside the error that quotes it (pytest's log capture would hide it in-process)."""
    arm = unstable_arm(tmp_path)
    proc = subprocess.run([sys.executable, "-m", "arm_reach.cli", "train", "smoke", "--out",
                           str(tmp_path / "run"), "-q", "--set", f"env.arm={arm}"],
                          env={**os.environ, "MUJOCO_GL": "disable"}, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 3, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "mjWARN_BADQACC" in proc.stderr and not (tmp_path / "run").exists()


def test_ray_addresses_are_checked_and_named_by_where_they_came_from(monkeypatch):
    from arm_reach import distributed
    monkeypatch.setenv("RAY_ADDRESS", "bogus")
    with pytest.raises(ValueError, match="^RAY_ADDRESS: expected HOST:PORT, got 'bogus'"):
        distributed.cluster_address(None)
    with pytest.raises(ValueError, match=r"^--address: the port must be 1\.\.65535, got 99999"):
        distributed.cluster_address("localhost:99999")
    # IPv6 in brackets reaches the probe (nothing listens on port 1)
    with pytest.raises(ValueError, match=r"^--address \[::1\]:1: no Ray cluster answers there"):
        distributed.cluster_address("[::1]:1")


def test_compare_on_ray_without_ray_makes_no_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if not installed
    out = tmp_path / "cmp"
    assert main(["compare", "smoke", "--backend", "ray", "--address", "127.0.0.1:1", "--out",
                 str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "--backend ray needs Ray: pip install" in err and not out.exists()


def test_an_unstable_member_beside_finished_stories_says_they_are_kept(tmp_path, capsys,
                                                                     monkeypatch):
    """A lockstep group of one worker runs in this process: MuJoCo "warns" from the moment
    baseline_seed0 has finished a story on."""
    from arm_reach.env import raw
    out = tmp_path / "cmp"
    counts = iter(range(10**6))
    monkeypatch.setattr(raw.RawArm, "warnings", lambda self: next(counts) if (
        out / "baseline_seed0" / "stories.csv").exists() else 0)
    assert main(["compare", "smoke", "--seeds", "2", "--conditions", "baseline", "--lockstep",
                 "--workers", "1", "--out", str(out), "-q"]) == 3
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "the simulation went unstable" in err, err
    assert "finished runs and stories are kept" in err, err
    assert (out / "baseline_seed0" / "stories.csv").is_file()


@pytest.mark.parametrize("ffmpeg", ["named", "none"])
def test_a_video_without_an_ffmpeg_that_runs_is_refused_before_any_rollout(tmp_path, capsys,
                                                                          monkeypatch, ffmpeg):
    """imageio would find out only at the first frame, after the rollouts, with a traceback."""
    import imageio_ffmpeg

    from arm_reach import render
    if ffmpeg == "named":
        monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(tmp_path / "no_such_ffmpeg"))
        said = f"IMAGEIO_FFMPEG_EXE='{tmp_path / 'no_such_ffmpeg'}': no program this machine"
    else:
        def none():
            raise RuntimeError("No ffmpeg exe could be found.")
        monkeypatch.delenv("IMAGEIO_FFMPEG_EXE", raising=False)
        monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", none)
        said = "no ffmpeg to write the MP4 with"
    monkeypatch.setattr(render, "probe_gl", lambda: pytest.fail("OpenGL asked for first"))
    out = tmp_path / "v.mp4"
    assert main(["video", "arm_2dof_simplification", "--out", str(out)]) == 4
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and said in err, err
    assert "Traceback" not in err and not out.exists()


def test_ctrl_c_while_an_extension_module_imports_is_one_line(tmp_path, capsys, monkeypatch):
    """A Ctrl-C that lands while mujoco or torch is being imported comes out of the import as
    ImportError('initialization failed') raised from it; and one while the parser is built,
    before any command's own handling. Each is the one line of a Ctrl-C, exit 130; an
    ImportError of its own is not taken for one."""
    import types

    import arm_reach.cli as cli

    def cut_short(*_):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as e:
            raise ImportError("initialization failed") from e

    class Importing(types.ModuleType):
        def __getattr__(self, name):
            cut_short()

    import arm_reach.training.run as run_module
    monkeypatch.setitem(sys.modules, "arm_reach.training.run", Importing("arm_reach.training.run"))
    assert main(["train", "smoke", "--out", str(tmp_path / "run")]) == 130
    assert capsys.readouterr().err == ("interrupted before the run directory was made; nothing "
                                       "to resume\n")
    assert not (tmp_path / "run").exists()
    monkeypatch.setitem(sys.modules, "arm_reach.training.run", run_module)  # the real one

    def begun_then_cut_short(config, run_dir, **_):  # a library loaded inside train()
        run_dir.mkdir()
        (run_dir / "config.yaml").write_text(dump_config(config))
        cut_short()

    monkeypatch.setattr(run_module, "train", begun_then_cut_short)
    assert main(["train", "smoke", "--out", str(tmp_path / "begun")]) == 130
    assert capsys.readouterr().err == (f"interrupted; resume with: arm-reach train --resume "
                                       f"{tmp_path / 'begun'} (the story in progress starts "
                                       "again)\n")
    monkeypatch.setattr(cli, "build_parser", cut_short)
    assert main(["train", "smoke"]) == 130
    assert capsys.readouterr().err == "interrupted before the command began; nothing to resume\n"

    def missing(*_):
        raise ImportError("no module named 'mujoco'")

    monkeypatch.setattr(cli, "build_parser", missing)
    with pytest.raises(ImportError, match="no module named"):
        main(["train", "smoke"])
