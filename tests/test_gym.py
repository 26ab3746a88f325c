import gymnasium as gym
import numpy as np
import pytest

import arm_reach.gym  # noqa: F401  (registers ArmReach-v0)


@pytest.mark.parametrize("kwargs", [{"target": [0.1, 0.05, 0.0]}, {"targets": "train"},
                                    {"config": "arm_6dof"}])
def test_passes_gymnasium_env_checker(kwargs):
    from gymnasium.utils.env_checker import check_env
    env = gym.make("ArmReach-v0", **kwargs)
    check_env(env.unwrapped)  # as users call it: no skip flags, rendering disabled
    if "config" in kwargs:  # the config's arm, its layout and its sizes
        assert env.action_space.shape == (6,) and env.observation_space.shape == (17,)


def test_reach_terminates_and_time_limit_truncates():
    env = gym.make("ArmReach-v0", target=[5.0, 0.0, 0.0], max_steps=30)
    env.reset(seed=0)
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
    ({"arm": "no_such_arm"}, "no_such_arm"),
])
def test_bad_constructor_arguments_are_one_clear_error(kwargs, needle):
    with pytest.raises(ValueError) as e:
        gym.make("ArmReach-v0", **kwargs)
    assert needle in str(e.value) and len(str(e.value).splitlines()) == 1


def test_same_seed_same_start():
    env = gym.make("ArmReach-v0")
    a, _ = env.reset(seed=4)
    b, _ = env.reset(seed=4)
    np.testing.assert_array_equal(a, b)


def test_stable_baselines3_ddpg_trains_on_it():
    sb3 = pytest.importorskip("stable_baselines3")
    env = gym.make("ArmReach-v0", targets="train", max_steps=100)
    model = sb3.DDPG("MlpPolicy", env, learning_starts=64, batch_size=64, seed=0,
                     policy_kwargs={"net_arch": [32]}, verbose=0)
    model.learn(total_timesteps=300)
    assert model.num_timesteps == 300
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(action)
