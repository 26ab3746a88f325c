import re

import numpy as np
import pytest
from conftest import ik_2dof, servo_to

import arm_reach
from arm_reach.config import EnvConfig, LayoutConfig
from arm_reach.env import load_physics, make_env, target_layout

FAR = np.array([0.5, 0.5, 0.0])


def test_specs(arm):
    env = arm_reach.make_env(arm, seed=0)
    n = env.physics.n_joints
    obs_dim = 2 * n + (3 if env.physics.target_frame == "polar" else 5)
    spec = env.observation_spec()["observation"]
    assert spec.shape == (obs_dim,) and np.issubdtype(spec.dtype, np.floating)
    a = env.action_spec()
    assert a.shape == (n,) and np.all(a.minimum == -1) and np.all(a.maximum == 1)
    ts = env.reset()
    for _ in range(50):
        assert ts.observation["observation"].shape == (obs_dim,)
        assert np.all(np.isfinite(ts.observation["observation"]))
        ts = env.step(np.random.default_rng(0).uniform(-1, 1, n))


def test_2dof_observation_is_paper_eq3():
    env = arm_reach.make_env("arm_2dof", seed=3)
    assert env.observation_spec()["observation"].shape == (7,)
    env.task.target_position = np.array([0.0, 0.1, 0.0])
    obs = env.reset().observation["observation"]
    q = env.physics.joint_angles()
    np.testing.assert_allclose(obs[:4], [np.sin(q[0]), np.cos(q[0]), np.sin(q[1]), np.cos(q[1])])
    np.testing.assert_allclose(obs[4:], [1.0, 0.0, 0.5], atol=1e-12)  # theta 90 deg, r = R / 2


@pytest.mark.parametrize("joint", [0, 1])
def test_held_action_moves_one_degree_per_step(joint):
    env = arm_reach.make_env("arm_2dof", seed=1)
    env.task.target_position = FAR
    env.reset()
    env.physics.set_pose(np.array([0.0, -2.0]))  # away from the elbow limit
    action = np.zeros(2)
    action[joint] = 1.0
    angles = []
    for _ in range(40):
        env.step(action)
        angles.append(env.physics.joint_angles()[joint])
    rates = np.rad2deg(np.diff(angles)[10:])  # once moving
    assert np.all(np.abs(rates - 1.0) <= 0.1), rates
    other = env.physics.joint_angles()[1 - joint]
    assert abs(other - [0.0, -2.0][1 - joint]) < np.deg2rad(1)


def test_joint_limits_hold():
    env = arm_reach.make_env("arm_2dof", seed=2)
    env.task.target_position = FAR
    env.reset()
    lo, hi = env.physics.joint_ranges()[1]
    for action in ([0.0, 1.0], [0.0, -1.0]):
        for _ in range(400):
            env.step(np.array(action))
        q = env.physics.joint_angles()[1]
        assert lo - 1e-3 <= q <= hi + 1e-3
        assert env.physics.data.ctrl[1] in (pytest.approx(lo), pytest.approx(hi))


def test_target_size_written_at_reset_is_scored():
    env = arm_reach.make_env("arm_2dof", seed=4)
    env.task.target_position = FAR
    env.reset()
    tip = env.physics.fingertip_position()
    # a target 0.03 m from the fingertip: reached with radius 0.035, not with 0.025
    for size, reached in ((0.035, True), (0.025, False)):
        env.task.target_size = size
        env.task.target_position = tip + np.array([0.03, 0.0, 0.0])
        env.reset()  # draws a new start pose; put the arm back where it was
        assert env.physics.target_size() == size
        assert env.physics.model.site_size[env.physics.model.name2id("target", "site"), 0] == size
        np.testing.assert_allclose(env.physics.target_position(), env.task.target_position)
        q = ik_2dof(tip[:2])
        env.physics.set_pose(q)
        assert env.physics.reached() == reached
        ts = env.step(np.zeros(2))
        assert (ts.reward == 10.0) == reached


def test_far_target_truncates_at_800_with_discount_1():
    env = arm_reach.make_env("arm_2dof", seed=5)
    env.task.target_position = FAR  # outside the reach
    env.reset()
    rewards = []
    while True:
        ts = env.step(np.array([1.0, 0.3]))
        rewards.append(ts.reward)
        if ts.last():
            break
    assert len(rewards) == 800
    assert np.allclose(rewards, -0.001)
    assert ts.discount == 1.0


def test_scripted_ik_reaches_layout_targets():
    physics = load_physics("arm_2dof")
    train, test = target_layout(physics, LayoutConfig())
    assert len(train) == 72 and len(test) == 24
    env = arm_reach.make_env("arm_2dof", seed=6)
    for target in np.concatenate([train[::7], test[::5]]):
        env.task.target_position, env.task.target_size = target, 0.01
        env.reset()
        *_, ts = servo_to(env, ik_2dof(target[:2]))
        assert ts.reward == 10.0 and ts.discount == 0.0, target


def test_success_on_the_last_step_is_terminal():
    target = np.array([0.12, 0.05, 0.0])

    def steps_to_reach(max_steps):
        env = arm_reach.make_env("arm_2dof", seed=8, config=EnvConfig(max_steps=max_steps))
        env.task.target_position = target
        env.reset()
        ts_all = list(servo_to(env, ik_2dof(target[:2])))
        return len(ts_all), ts_all[-1]

    n, ts = steps_to_reach(800)
    assert ts.discount == 0.0 and n < 800
    n2, ts2 = steps_to_reach(n)  # the time limit falls on the step of the reach
    assert n2 == n and ts2.reward == 10.0 and ts2.discount == 0.0


def test_same_seed_same_trajectory_other_seed_other_start():
    def trajectory(seed):
        env = arm_reach.make_env("arm_2dof", seed=seed)
        env.task.target_position = FAR
        rng = np.random.default_rng(0)
        out = [env.reset().observation["observation"]]
        for _ in range(30):
            out.append(env.step(rng.uniform(-1, 1, 2)).observation["observation"])
        return np.array(out)

    np.testing.assert_array_equal(trajectory(11), trajectory(11))
    assert not np.allclose(trajectory(11)[0], trajectory(12)[0])


def test_start_pose_is_redrawn_when_already_inside_target():
    env = arm_reach.make_env("arm_2dof", seed=0)
    env.task.target_position = np.array([0.05, 0.0, 0.0])
    env.task.target_size = 0.15  # covers much of the workspace
    for _ in range(20):
        env.reset()
        assert not env.physics.reached()


def test_make_env_takes_an_mjcf_path(tmp_path):
    from arm_reach.resources import resolve_arm
    path = tmp_path / "my_arm.xml"
    path.write_text(resolve_arm("arm_2dof").read_text())
    env = arm_reach.make_env(path, seed=0)
    assert env.reset().observation["observation"].shape == (7,)


def test_a_relative_mjcf_path_is_kept_absolute_so_a_run_works_from_any_folder(tmp_path,
                                                                              monkeypatch):
    from arm_reach.config import load_config
    from arm_reach.resources import resolve_arm
    (tmp_path / "my_arm.xml").write_text(resolve_arm("arm_2dof").read_text())
    monkeypatch.chdir(tmp_path)
    config = load_config("smoke", ["env.arm=my_arm.xml"])
    assert config.env.arm == str(tmp_path / "my_arm.xml")
    assert load_config("smoke", ["env.arm=arm_6dof"]).env.arm == "arm_6dof"  # names stay
    env = make_env("my_arm.xml", config=config.env)  # the same arm, given both ways
    monkeypatch.chdir("/")
    assert env.reset().observation["observation"].shape == (7,)
    assert make_env(config=config.env).action_spec().shape == (2,)


def test_unknown_arm_names_the_choices():
    with pytest.raises(ValueError, match=re.escape(
            "env.arm: unknown arm 'no_such_arm': allowed are ['arm_2dof', 'arm_6dof', 'jaco'] "
            "or a path to an MJCF file")):
        arm_reach.make_env("no_such_arm")


def test_model_without_conventions_is_refused(tmp_path):
    path = tmp_path / "bare.xml"
    path.write_text("<mujoco><worldbody><body name='base'><joint name='j' type='hinge'/>"
                    "<geom size='0.1'/></body></worldbody>"
                    "<actuator><position joint='j'/></actuator></mujoco>")
    with pytest.raises(ValueError, match=re.escape(
            f"env.arm: {path}: the MJCF model lacks the body 'target_body' (see docs/ASSETS.md)")):
        arm_reach.make_env(path).reset()


def test_a_target_covering_the_workspace_is_refused_not_looped_on():
    env = arm_reach.make_env("arm_2dof", seed=0)
    env.task.target_position, env.task.target_size = np.zeros(3), 0.5
    with pytest.raises(ValueError, match="whole workspace"):
        env.reset()


def test_observe_size_appends_the_radius_over_the_reach():
    from arm_reach.config import EnvConfig
    env = arm_reach.make_env("arm_2dof", seed=3, config=EnvConfig(observe_size=True))
    assert env.observation_spec()["observation"].shape == (8,)
    env.task.target_position, env.task.target_size = np.array([0.0, 0.1, 0.0]), 0.04
    obs = env.reset().observation["observation"]
    assert obs[-1] == pytest.approx(0.04 / 0.2)
    plain = arm_reach.make_env("arm_2dof", seed=3)
    plain.task.target_position, plain.task.target_size = np.array([0.0, 0.1, 0.0]), 0.04
    np.testing.assert_array_equal(plain.reset().observation["observation"], obs[:-1])


def test_kinematic_joints_follow_the_action_exactly_and_have_no_dynamics():
    from arm_reach.config import EnvConfig
    env = arm_reach.make_env("arm_2dof", seed=1, config=EnvConfig(joints="kinematic"))
    env.task.target_position = FAR
    env.reset()
    q0 = env.physics.joint_angles()
    t0 = env.physics.time()
    for k in range(1, 11):
        env.step(np.array([1.0, -0.5]))
        np.testing.assert_allclose(env.physics.joint_angles(),
                                   q0 + np.deg2rad([1.0, -0.5]) * k, atol=1e-12)
    assert env.physics.time() == t0 and np.all(env.physics.data.qvel == 0)
    tip = env.physics.fingertip_position()  # the kinematics are up to date after a step
    q = env.physics.joint_angles()
    np.testing.assert_allclose(tip[:2], [0.1 * np.cos(q[0]) + 0.1 * np.cos(q[0] + q[1]),
                                         0.1 * np.sin(q[0]) + 0.1 * np.sin(q[0] + q[1])],
                               atol=1e-9)


@pytest.mark.parametrize("value", [0, -0.05, float("nan"), float("inf"), None, "abc",
                                   [0.02, 0.03], "0.02", np.array("0.02"), True,
                                   np.bool_(True)])
def test_a_target_size_that_no_target_can_have_is_refused_where_it_is_set(value):
    env = make_env("arm_2dof", seed=0)
    with pytest.raises(ValueError, match="target_size: a radius in metres, one finite number"):
        env.task.target_size = value
    assert env.task.target_size == 0.01  # unchanged


@pytest.mark.parametrize("value", [[0.1, 0.05], [0.1, 0.05, 0.0, 0.0], [np.nan, 0, 0],
                                   [np.inf, 0, 0], None, "abc", np.zeros((2, 3)),
                                   ["0.1", 0, 0], np.array(["0.1", "0", "0"])])
def test_a_target_position_that_is_not_a_point_is_refused_where_it_is_set(value):
    env = make_env("arm_2dof", seed=0)
    with pytest.raises(ValueError, match=r"target_position: a point \(x, y, z\)"):
        env.task.target_position = value


def test_the_target_position_is_copied_so_that_changing_the_array_later_changes_nothing():
    env = make_env("arm_2dof", seed=0)
    target = np.array([0.1, 0.05, 0.0])
    env.task.target_position = target
    target[0] = 5.0
    env.reset()
    assert env.physics.target_position()[0] == pytest.approx(0.1)


@pytest.mark.parametrize("action", [[1.0], [1.0, 2.0, 3.0], [np.nan, 0.0], None, "ab"])
def test_an_action_of_the_wrong_shape_or_not_finite_is_refused(action):
    env = make_env("arm_2dof", seed=0)
    env.reset()
    with pytest.raises(ValueError, match="action: 2 finite numbers"):
        env.step(action)


@pytest.mark.parametrize("kwargs,error,needle", [
    ({"arm": 5}, TypeError, "arm: an arm's name or the path"),
    ({"seed": 1.5}, ValueError, "seed: None or an integer"),
    ({"seed": -1}, ValueError, "seed: None or an integer"),
    ({"seed": 2**32}, ValueError, "seed: None or an integer"),
    ({"config": {"arm": "arm_2dof"}}, TypeError, "config: an arm_reach.config.EnvConfig"),
])
def test_make_env_names_an_argument_it_cannot_use(kwargs, error, needle):
    with pytest.raises(error, match=needle):
        make_env(**{"arm": "arm_2dof", **kwargs})


@pytest.mark.parametrize("kwargs,needle", [
    ({"max_steps": 0}, "env.max_steps: must be >= 1, got 0"),
    ({"joints": "bogus"}, "env.joints: allowed are 'servo' | 'kinematic', got 'bogus'"),
    ({"action_deg": -5.0}, "env.action_deg: must be > 0 and <= 360, got -5.0"),
    ({"action_deg": float("nan")}, "env.action_deg: must be a finite number, got nan"),
])
def test_a_config_made_in_code_is_checked_as_a_yaml_one_is(kwargs, needle):
    from arm_reach.config import ConfigError
    with pytest.raises(ConfigError, match=re.escape(needle)):
        make_env("arm_2dof", config=EnvConfig(**kwargs))


def test_the_arm_is_the_configs_unless_both_are_given_and_differ():
    assert make_env(config=EnvConfig(arm="arm_6dof")).action_spec().shape == (6,)
    assert make_env().action_spec().shape == (2,)
    # a config that leaves the arm at its default takes the arm given
    env = make_env("arm_6dof", config=EnvConfig(observe_size=True, max_steps=np.int64(50)))
    assert env.action_spec().shape == (6,) and env.task.config.max_steps == 50
    with pytest.raises(ValueError, match="arm: 'arm_2dof', but config.arm is 'arm_6dof'"):
        make_env("arm_2dof", config=EnvConfig(arm="arm_6dof"))


def test_make_env_takes_numpy_integer_seeds_and_paths():
    from arm_reach.resources import resolve_arm
    a = make_env(resolve_arm("arm_2dof"), seed=np.uint32(3)).reset().observation["observation"]
    b = make_env("arm_2dof", seed=3).reset().observation["observation"]
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("period, n_sub", [(0.01, 5), (0.02, 10), (0.002, 1)])
def test_the_control_period_is_a_config_value(period, n_sub):
    env = make_env("arm_2dof", seed=0, config=EnvConfig(control_timestep=period))
    env.reset()
    t0 = env.physics.time()
    env.step(np.zeros(2))
    assert env.control_timestep() == pytest.approx(period)
    assert env.physics.time() - t0 == pytest.approx(n_sub * 0.002)


@pytest.mark.parametrize("old,new,needle", [
    ('<position name="shoulder" joint="shoulder" class="arm"/>',
     '<motor name="shoulder" joint="shoulder"/>',
     r"position servo \(<position>\) on a hinge joint \(not: shoulder\)"),
    ('name="reach" data="0.2"', 'name="reach" data="0"', "'reach' must be the arm's reach"),
    ('name="reach" data="0.2"', 'name="reach" data="-0.2"', "> 0, got -0.2"),
])
def test_a_model_that_breaks_a_convention_quietly_is_refused(tmp_path, old, new, needle):
    """A motor in place of a servo, or a reach of zero, would train on, with targets out of
    reach or a division by zero in the observation."""
    from arm_reach.resources import data_dir
    text = (data_dir("assets") / "arm_2dof.xml").read_text()
    assert old in text
    path = tmp_path / "edited.xml"
    path.write_text(text.replace(old, new))
    with pytest.raises(ValueError, match=needle):
        arm_reach.make_env(path).reset()
