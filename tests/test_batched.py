"""The batched engine computes what the reference step loop (dm_control's Environment.step)
computes: the same transitions, the same logs, the same weights."""

import numpy as np
import pytest
from conftest import assert_same_agent, without_wall

from arm_reach.config import ConfigError, load_config
from arm_reach.env import target_layout
from arm_reach.io import read_csv
from arm_reach.training import stories
from arm_reach.training.batched import drive_batched
from arm_reach.training.evaluation import Evaluator
from arm_reach.training.lockstep import build_lockstep
from arm_reach.training.run import build_learner, train


@pytest.mark.parametrize("overrides", [
    [],
    ["memory.relabel_size=true", "env.observe_size=true", "recording.stories=[2]",
     "recording.every=2"],
    ["env.arm=arm_6dof", "story.count=1", "story.max_episodes=4"],
    ["env.joints=kinematic", "story.end_rule=cumulative", "story.max_steps=600"],
    ["memory.main_episodes=reached", "curriculum.s_min=0.06", "env.action_deg=5",
     "curriculum.performance_threshold=0.5"],  # reached episodes at S_min, in R_M for story 2
    ["agent.update=native", "env.arm=arm_6dof", "story.count=1", "story.max_episodes=4"],
    ["env.control_timestep=0.02", "story.count=1"],  # 10 sub-steps a step, not 5
])
def test_batched_and_reference_runs_are_identical(tmp_path, overrides):
    config = load_config("smoke", overrides)
    ref = train(config, tmp_path / "ref", engine="reference")
    fast = train(config, tmp_path / "fast")
    assert (fast / "episodes.csv").read_text() == (ref / "episodes.csv").read_text()
    assert without_wall(read_csv(fast / "stories.csv")) == without_wall(
        read_csv(ref / "stories.csv"))
    assert_same_agent(fast / "agent.pt", ref / "agent.pt")  # networks, targets, optimisers
    if config.recording.stories:
        assert (fast / "recordings" / "story_0002.npz").read_bytes() == (
            ref / "recordings" / "story_0002.npz").read_bytes()


def test_batched_transitions_equal_the_reference_ones():
    """Every stored transition, field by field, for one story of two members in a group."""
    configs = [load_config("smoke", ["story.count=1", f"seed={s}"]) for s in (0, 1)]
    agent, learners = build_lockstep(configs)
    target = np.array([0.1, 0.05, 0.0])
    drive_batched([stories.run_story(lr, 1, target) for lr in learners], learners, agent)
    for i, config in enumerate(configs):
        ref = build_learner(config)
        stories.drive(stories.run_story(ref, 1, target), ref)
        for name in ("local", "main"):
            got, want = getattr(learners[i], name), getattr(ref, name)
            assert len(got) == len(want) > 0, name
            for f in ("obs", "action", "reward", "next_obs", "terminal", "distance"):
                np.testing.assert_array_equal(getattr(got, f)[:len(got)],
                                              getattr(want, f)[:len(got)], err_msg=f"{name}.{f}")


def test_a_group_must_share_agent_env_and_memory_settings():
    with pytest.raises(ConfigError, match="memory: lockstep members must share"):
        build_lockstep([load_config("smoke"), load_config("smoke", ["memory.relabel_size=true"])])


def test_mujoco_warnings_stop_the_batched_run(tmp_path, monkeypatch):
    from arm_reach.env import raw
    from arm_reach.errors import UnstableSimulationError
    counts = iter(range(1000))
    monkeypatch.setattr(raw.RawArm, "warnings", lambda self: next(counts))  # always more
    with pytest.raises(UnstableSimulationError, match="the simulation went unstable"):
        train(load_config("smoke", ["story.count=1", "story.max_episodes=1"]), tmp_path / "r")


@pytest.mark.parametrize("overrides", [[], ["env.arm=arm_6dof"], ["env.joints=kinematic"],
                                       ["env.observe_size=true"], ["env.control_timestep=0.02"]])
def test_the_batched_evaluation_is_the_reference_one(monkeypatch, overrides):
    """Evaluation on raw MuJoCo (the default) is evaluation through dm_control's
    Environment.step: the actor sees the same observations, step for step, and the same
    targets are reached in the same steps (large targets, so that some are)."""
    config = load_config("smoke", ["curriculum.s_min=0.06", "env.action_deg=5",
                                   "env.max_steps=60", *overrides])
    learner = build_learner(config)
    train_targets, test_targets = target_layout(learner.env.physics, config.layout)
    evaluator = Evaluator(config, {"train": train_targets, "test": test_targets})
    act, seen, results = learner.agent.act, {}, {}
    for engine in ("reference", "batched"):
        seen[engine] = []

        def spy(obs, log=seen[engine]):
            log.append(np.array(obs))
            return act(obs)
        monkeypatch.setattr(learner.agent, "act", spy)
        results[engine] = evaluator.run(learner.agent, engine=engine)
    ref, new = results["reference"], results["batched"]
    assert len(seen["reference"]) == len(seen["batched"]) > 1
    assert all(np.array_equal(a, b) for a, b in zip(seen["reference"], seen["batched"]))
    assert ref.keys() == new.keys()
    for k, v in ref.items():
        assert v == new[k] or (v != v and new[k] != new[k]), k  # nan: no success in the set
    reached = sum(ref["train_per_target"]) + sum(ref["test_per_target"])
    assert 0 < reached < len(evaluator.targets), reached
