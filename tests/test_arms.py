"""Contracts every arm meets: the same task code, controller, memories, agent and training."""

import json

import numpy as np
import pytest
from conftest import ARM_CONFIGS, ik

import arm_reach
from arm_reach.agents import load_agent
from arm_reach.config import load_config
from arm_reach.env import load_physics, target_layout
from arm_reach.io import read_csv
from arm_reach.training.run import train


def test_held_action_moves_each_joint_one_degree_per_step(arm):
    env = arm_reach.make_env(arm, seed=1)
    env.task.target_position = np.array([9.0, 0.0, 0.0])
    mid = env.physics.joint_ranges().mean(axis=1)
    for j in range(env.physics.n_joints):
        env.reset()
        env.physics.set_pose(mid)
        action = np.zeros(env.physics.n_joints)
        action[j] = 1.0
        angles = []
        for _ in range(30):
            env.step(action)
            angles.append(env.physics.joint_angles()[j])
        rates = np.rad2deg(np.diff(angles)[10:])
        assert np.all(np.abs(rates - 1.0) <= 0.1), (j, rates)


def test_servos_hold_the_arm_against_gravity(arm):
    env = arm_reach.make_env(arm, seed=2)
    env.task.target_position = np.array([9.0, 0.0, 0.0])
    env.reset()
    pose = env.physics.joint_ranges().mean(axis=1)
    env.physics.set_pose(pose)
    for _ in range(300):  # three seconds, no action
        env.step(np.zeros(env.physics.n_joints))
    assert np.max(np.abs(env.physics.joint_angles() - pose)) < np.deg2rad(3)
    assert np.max(np.abs(env.physics.data.qvel)) < 1e-2


def test_limits_hold_and_observation_is_the_spec(arm):
    env = arm_reach.make_env(arm, seed=3)
    env.task.target_position = np.array([0.1, 0.2, 0.3])
    obs = env.reset().observation["observation"]
    n = env.physics.n_joints
    spherical = env.physics.target_frame == "spherical"
    assert obs.shape == (2 * n + (5 if spherical else 3),)
    offset = env.task.target_position - env.physics.base_position()
    r = np.linalg.norm(offset if spherical else offset[:2]) / env.physics.reach
    assert obs[-1] == pytest.approx(r)
    lo, hi = env.physics.joint_ranges().T
    limited = env.physics.joint_limited()
    for a in (1.0, -1.0):
        for _ in range(400):
            env.step(np.full(n, a))
        q = env.physics.joint_angles()
        assert np.all(q[limited] >= lo[limited] - 0.02) and np.all(q[limited] <= hi[limited] + 0.02)


def test_every_layout_target_is_reachable(arm):
    config = load_config(ARM_CONFIGS[arm])
    physics = load_physics(arm)
    train_t, test_t = target_layout(physics, config.layout)
    assert len(train_t) == 72 and len(test_t) == 24
    for i, target in enumerate(np.concatenate([train_t, test_t])):
        q = ik(physics, target, seed=i)
        assert q is not None, f"target {i} {target} unreachable"
        lo, hi = physics.joint_ranges().T
        assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)


def test_smoke_training_runs_on_every_arm(arm, tmp_path):
    config = load_config("smoke", [f"env.arm={arm}", "story.count=1", "story.max_episodes=3",
                                   "env.max_steps=40"])
    run = train(config, tmp_path / "run")
    assert json.loads((run / "metrics.json").read_text())["stories"] == 1
    (story,), episodes = read_csv(run / "stories.csv"), read_csv(run / "episodes.csv")
    # at most max_episodes (3), or a solve within them and the fine-tune's 2 episodes after
    assert 1 <= len(episodes) == int(story["episodes"]) <= 3 + 2
    assert all(1 <= int(e["steps"]) <= 40 for e in episodes)
    agent, saved = load_agent(run / "agent.pt")
    assert saved.env.arm == arm
    assert (agent.obs_dim, agent.action_dim) == arm_reach.make_env(arm).dims


def test_target_and_fingertip_are_drawn_by_default(arm):
    import mujoco
    physics = load_physics(arm)
    m = physics.model.ptr
    for name in ("target", "fingertip"):
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
        assert m.site_group[site] <= 2, name  # mjvOption shows groups 0-2 by default
        assert m.site_rgba[site, 3] > 0.3, name
