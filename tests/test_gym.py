from decimal import Decimal
from fractions import Fraction
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import arm_reach.gym  # noqa: F401  (registers ArmReach-v0)
from arm_reach.gym import ArmReachEnv


@pytest.mark.parametrize("kwargs", [{"target": [0.1, 0.05, 0.0]}, {"targets": "train"},
                                    {"config": "arm_6dof"}])
def test_passes_gymnasium_env_checker(kwargs):
    from gymnasium.utils.env_checker import check_env
    env = gym.make("ArmReach-v0", **kwargs)
    check_env(env.unwrapped)  # as users call it: no skip flags, rendering disabled
    if "config" in kwargs:  # the config's arm, its layout and its sizes
        assert env.action_space.shape == (6,) and env.observation_space.shape == (17,)


def test_reach_terminates_and_time_limit_truncates():
    env = gym.make("ArmReach-v0", target=[0.2, 0.0, 0.0], max_steps=30)  # at the reach's edge
    env.reset(seed=0)
    env.action_space.seed(0)  # 30 random steps that do not reach it
    for _ in range(30):
        _, r, term, trunc, _ = env.step(env.action_space.sample())
        assert r == pytest.approx(-0.001)
    assert (term, trunc) == (False, True)
    env = gym.make("ArmReach-v0", target=[0.2, 0.0, 0.0], target_size=0.02)  # arm stretched
    obs, _ = env.reset(seed=1)
    for _ in range(800):  # a proportional controller toward q = 0, read from the observation
        q = np.arctan2(obs[[0, 2]], obs[[1, 3]])
        obs, r, term, trunc, info = env.step(np.clip(-np.rad2deg(q), -1, 1).astype(np.float32))
        if term or trunc:
            break
    assert (r, term, trunc, info["is_success"]) == (10.0, True, False, True)


def test_arm_and_max_steps_override_the_config_and_are_checked():
    for seven in (np.array(7), np.int64(7)):  # numpy's integers, of any shape () too
        assert gym.make("ArmReach-v0", max_steps=seven).unwrapped._env._step_limit == 7
    env = gym.make("ArmReach-v0", config="smoke", arm="arm_6dof", max_steps=7)
    assert env.action_space.shape == (6,)
    env.reset(seed=0)
    for _ in range(7):
        *_, term, trunc, _ = env.step(np.zeros(6, np.float32))
    assert trunc and not term
    planar = gym.make("ArmReach-v0", target=[0.1, 0.05])  # z = 0 for a planar target
    assert planar.unwrapped._targets.tolist() == [[0.1, 0.05, 0.0]]


@pytest.mark.parametrize("kwargs, needle", [
    ({"max_steps": 0}, "env.max_steps: must be >= 1, got 0"),
    ({"target_size": -1.0}, "target_size: must be a finite number > 0"),
    ({"target_size": float("nan")}, "target_size: must be a finite number > 0"),
    ({"target": [0.1, 0.05, 0.0], "targets": "test"}, "target and targets: give one"),
    ({"targets": "bogus"}, "targets: allowed are 'train', 'test', got 'bogus'"),
    ({"target": [0.1]}, "target: expected [x, y] or [x, y, z] in metres, got [0.1]"),
    ({"arm": "no_such_arm"}, "env.arm: unknown arm 'no_such_arm': allowed are"),
])
def test_bad_constructor_arguments_are_one_clear_error(kwargs, needle):
    with pytest.raises(ValueError) as e:
        gym.make("ArmReach-v0", **kwargs)
    assert needle in str(e.value) and len(str(e.value).splitlines()) == 1


def test_same_seed_same_start_other_seed_other_start():
    env = gym.make("ArmReach-v0")
    a, _ = env.reset(seed=4)
    b, _ = env.reset(seed=4)
    c, _ = env.reset(seed=5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_stable_baselines3_ddpg_trains_on_it():
    sb3 = pytest.importorskip("stable_baselines3")
    env = gym.make("ArmReach-v0", targets="train", max_steps=100)
    model = sb3.DDPG("MlpPolicy", env, learning_starts=64, batch_size=64, seed=0,
                     policy_kwargs={"net_arch": [32]}, verbose=0)
    before = [p.detach().clone() for p in model.actor.parameters()]
    model.learn(total_timesteps=300)
    assert model.num_timesteps == 300
    # it learned from the environment's transitions: 300 - 64 gradient steps moved the actor
    assert any(not (a == p.detach()).all() for a, p in zip(before, model.actor.parameters()))
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(action)


def one_line(e: pytest.ExceptionInfo) -> str:
    text = str(e.value)
    assert len(text.splitlines()) == 1, text
    return text


@pytest.mark.parametrize("kwargs, error, needles", [
    ({"target": "abc"}, TypeError, ["target: expected [x, y] or [x, y, z] in metres, got 'abc'"]),
    ({"target": {}}, TypeError, ["target: expected [x, y] or [x, y, z] in metres, got {}"]),
    ({"target": [0.1, None]}, TypeError, ["target: expected [x, y]"]),
    ({"target": [[0.1], [0.1, 0.2]]}, TypeError, ["target: expected [x, y]"]),
    ({"target": [0.1, float("inf")]}, ValueError, ["target: expected [x, y]"]),
    ({"target": [10, 10]}, ValueError, ["target: [10.0, 10.0, 0.0]", "reach of 0.200 m"]),
    ({"target": [0.0, -0.2000001]}, ValueError, ["target:", "beyond its reach"]),
    ({"target": [0.1, 0.05, 0.3]}, ValueError, ["target: this arm is planar", "z = 0"]),
    ({"target": [0.5, 0.5, 0.3], "config": "arm_6dof"}, ValueError, ["reach of 0.500 m"]),
    ({"target_size": "0.1"}, TypeError, ["target_size: must be a finite number > 0", "'0.1'"]),
    ({"target_size": [0.1]}, TypeError, ["target_size: must be a finite number > 0", "[0.1]"]),
    ({"target_size": True}, TypeError, ["target_size: must be a finite number > 0", "True"]),
    ({"target": [0.1, 0.05], "config": {"curriculum": {"s_min": 1.0, "s_max": 1.0}}}, ValueError,
     ["curriculum.s_min: 1.0 m covers the whole workspace"]),
    ({"target_size": 10}, ValueError, ["target_size: 10.0 m covers the whole workspace"]),
    ({"target_size": 10, "targets": "test"}, ValueError, ["target_size: 10.0 m covers"]),
    ({"target_size": 10, "target": [0.1, 0.05]}, ValueError, ["target_size: 10.0 m covers"]),
    ({"arm": ""}, ValueError, ["arm: expected an arm name", "got ''"]),
    ({"arm": "  "}, ValueError, ["arm: expected an arm name"]),
    ({"arm": 5}, TypeError, ["arm: expected an arm name", "got 5"]),
    ({"config": 5}, TypeError, ["config: expected a packaged config name", "or a dict, got 5"]),
    ({"targets": np.zeros((2, 3))}, ValueError, ["targets: allowed are 'train', 'test', got"]),
    ({"max_steps": float("nan")}, ValueError, ["max_steps: must be an integer >= 1, got nan"]),
    ({"max_steps": float("inf")}, ValueError, ["max_steps: must be an integer >= 1, got inf"]),
    ({"max_steps": np.float32("nan")}, ValueError, ["max_steps: must be an integer >= 1, got nan"]),
    ({"max_steps": Fraction(5)}, TypeError, ["max_steps: must be an integer >= 1, got"]),
    ({"max_steps": Decimal(5)}, TypeError, ["max_steps: must be an integer >= 1, got"]),
    ({"max_steps": "5"}, TypeError, ["max_steps: must be an integer >= 1, got '5'"]),
    # the suite runs with MUJOCO_GL=disable (conftest): no mode renders, and the error says why
    # gymnasium.make turns 'human' into 'rgb_array' under its HumanRendering wrapper
    ({"render_mode": "human"}, ValueError,
     ["render_mode: no mode renders with MUJOCO_GL=disable", "'human', which gymnasium.make",
      "needs OpenGL (MUJOCO_GL=egl); allowed here is None, got 'rgb_array'"]),
    ({"render_mode": "rgb_array"}, ValueError, ["allowed here is None, got 'rgb_array'"]),
    ({"render_mode": "rgb"}, ValueError, ["allowed here is None, got 'rgb'"]),
])
def test_bad_arguments_name_themselves_at_construction(kwargs, error, needles):
    with pytest.raises(error) as e:
        gym.make("ArmReach-v0", **kwargs)
    text = one_line(e)
    assert all(needle in text for needle in needles), text


@pytest.mark.parametrize("kwargs", [
    {"target": [0.2, 0.0]},  # on the edge of the reach
    {"target": np.array([[0.0, -0.2 + 1e-12, 0.0]])},  # within the tolerance, any array shape
    {"target": [0.1, 0.05, 0.3], "config": "arm_6dof"},  # a spatial arm takes a z
    {"target_size": np.float32(0.02), "target": (0, 0.15)},
    {"target_size": 0.05, "arm": "arm_6dof", "targets": "test"},
])
def test_good_arguments_are_still_taken(kwargs):
    env = gym.make("ArmReach-v0", **kwargs)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("action", [[0.0], [0.0, 0.0, 0.0], [[0.0, 0.0]], 0.5, []])
def test_step_refuses_an_action_of_the_wrong_shape(action):
    env = ArmReachEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError) as e:
        env.step(action)
    text = one_line(e)
    assert text.startswith("action: expected shape (2,) (action_space.shape), got shape"), text


@pytest.mark.parametrize("action", [None, "ab", ["0.5", "0.5"], [True, False], [0.0, None],
                                    {"a": 1}, [[0.0], [0.0, 0.0]], [1j, 0]])
def test_step_refuses_a_non_numeric_action(action):
    env = ArmReachEnv()
    env.reset(seed=0)
    with pytest.raises(TypeError) as e:
        env.step(action)
    assert one_line(e).startswith("action: expected numbers in an array of shape (2,)")


@pytest.mark.parametrize("action", [[np.nan, np.nan], [np.inf, 0.0], [0.0, -np.inf]])
def test_step_refuses_a_non_finite_action(action):
    env = ArmReachEnv()
    env.reset(seed=0)
    data = env.unwrapped._env.physics.data
    before = data.qpos.copy(), data.ctrl.copy(), data.time
    with pytest.raises(ValueError) as e:
        env.step(action)
    assert one_line(e).startswith("action: must be finite numbers")
    # the refused action left the simulation as it was
    np.testing.assert_array_equal(data.qpos, before[0])
    np.testing.assert_array_equal(data.ctrl, before[1])
    assert data.time == before[2]
    env.step([0.0, 0.0])


def test_out_of_range_actions_are_clipped_to_the_action_space():
    def after(action):
        env = ArmReachEnv()
        env.reset(seed=3)
        return env.step(action)[0], env.unwrapped._env.physics.data.ctrl.copy()
    big, clipped, small = after([1e9, -5]), after([1, -1]), after([0.5, -0.5])
    np.testing.assert_array_equal(big[0], clipped[0])
    np.testing.assert_array_equal(big[1], clipped[1])
    assert not np.array_equal(big[1], small[1])
    ints = after(np.array([2, -2], np.int64))  # ints are numbers too, clipped the same
    np.testing.assert_array_equal(ints[1], clipped[1])


def test_step_needs_a_reset_first_and_after_the_episode_ends():
    env = ArmReachEnv(max_steps=2)
    with pytest.raises(ResetNeeded) as e:
        env.step([0.0, 0.0])
    assert "call reset() first" in one_line(e)
    env.reset(seed=0)
    assert env.step([0.0, 0.0])[3] is False
    assert env.step([0.0, 0.0])[3] is True  # truncated
    with pytest.raises(ResetNeeded) as e:
        env.step([0.0, 0.0])
    assert "call reset() first" in one_line(e)
    env.reset()
    env.step([0.0, 0.0])


@pytest.mark.parametrize("seed, error", [(2**70, ValueError), (2**32, ValueError),
                                         (-1, ValueError), (1.5, TypeError), ("3", TypeError),
                                         (True, TypeError), (np.float64(3), TypeError)])
def test_reset_refuses_a_seed_outside_the_task_streams_range(seed, error):
    env = ArmReachEnv()
    with pytest.raises(error) as e:
        env.reset(seed=seed)
    assert one_line(e).startswith("seed: must be None or an integer in [0, 2**32 - 1], got")


@pytest.mark.parametrize("first", [{"seed": -1}, {"options": {"a": 1}}])
def test_a_refused_first_reset_leaves_the_made_environment_usable(first):
    env = gym.make("ArmReach-v0", max_steps=5)
    with pytest.raises(ValueError):
        env.reset(**first)
    env.reset(seed=1)
    obs, *_ = env.step(np.zeros(2))
    assert env.observation_space.contains(obs)


def test_reset_takes_seeds_across_the_whole_range_and_numpy_integers():
    env = ArmReachEnv()
    top, _ = env.reset(seed=2**32 - 1)
    a, _ = env.reset(seed=np.int64(7))
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c) and not np.array_equal(a, top)


@pytest.mark.parametrize("options", [{"target": [0.1, 0.05]}, {"target_size": 0.02}, "x"])
def test_reset_refuses_options_it_would_ignore(options):
    env = ArmReachEnv()
    with pytest.raises(ValueError) as e:
        env.reset(seed=0, options=options)
    assert one_line(e).startswith("options: this environment takes no reset options")
    env.reset(seed=0, options={})


def test_an_empty_config_name_is_named_as_such_not_as_the_current_folder():
    from arm_reach.config import ConfigError
    with pytest.raises(ConfigError, match="config '': an empty name; give a YAML file's path"):
        gym.make("ArmReach-v0", config="")


def test_a_packaged_arm_without_a_config_takes_its_own():
    """gym.make(..., arm="arm_6dof"): the arm's packaged config (S_min 0.025 m, rings fitted to
    it), not the 2-DoF arm's sizes and targets; a config given names what it names."""
    from arm_reach.config import load_config
    from arm_reach.env import load_physics, target_layout
    own, plain = load_config("arm_6dof"), load_config("smoke", ["env.arm=arm_6dof"])
    assert own.curriculum.s_min != plain.curriculum.s_min  # else this test says nothing
    train, _ = target_layout(load_physics("arm_6dof"), own.layout)
    env = gym.make("ArmReach-v0", arm="arm_6dof").unwrapped
    assert env._size == own.curriculum.s_min and np.array_equal(env._targets, train)
    env = gym.make("ArmReach-v0", arm="arm_6dof", config="smoke").unwrapped
    assert env._size == plain.curriculum.s_min
    from arm_reach.resources import data_dir
    for same in (Path("arm_6dof"), data_dir("assets") / "arm_6dof.xml",  # the same arm named
                 str(data_dir("assets") / "arm_6dof.xml")):                # otherwise
        env = gym.make("ArmReach-v0", arm=same).unwrapped
        assert env._size == own.curriculum.s_min and np.array_equal(env._targets, train), same
