"""A Gymnasium face over the same dm_control task, so other libraries can train on it.

    import gymnasium as gym, arm_reach.gym
    env = gym.make("ArmReach-v0", arm="arm_2dof", target=[0.1, 0.05, 0.0])   # a fixed target
    env = gym.make("ArmReach-v0", arm="arm_2dof", targets="train")           # the layout

Reaching the target is `terminated`; the time limit is `truncated` (it is not terminal).
Arguments are checked at the call: a bad one is a single-line ValueError or TypeError that
names it and what is allowed.
"""

from __future__ import annotations

import json
import math
import numbers
import os
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from arm_reach.config import load_config
from arm_reach.env import check_target_size, make_env, target_layout
from arm_reach.resources import asset_names, data_dir

MAX_SEED = 2**32 - 1  # the task's start-pose stream is a numpy RandomState
_TOLERANCE = 1e-9  # metres: slack for a target on the edge of the reach or on the plane


def _show(value: Any, limit: int = 80) -> str:
    """`value` for a one-line message: arrays as lists, whitespace folded, long ones cut."""
    text = " ".join(repr(value.tolist() if isinstance(value, np.ndarray) else value).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _numbers(value: Any) -> np.ndarray | None:
    """`value` as a float array, or None if it is not (an array of) real numbers; bools,
    strings, dicts, None and ragged lists are not."""
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        return None
    return a.astype(float) if a.dtype.kind in "iuf" else None


def _check_target_size(target_size: Any) -> float:
    if isinstance(target_size, (bool, np.bool_)) or not isinstance(target_size, numbers.Real):
        raise TypeError(f"target_size: must be a finite number > 0 (metres), got "
                        f"{_show(target_size)}")
    if not (math.isfinite(target_size) and target_size > 0):
        raise ValueError(f"target_size: must be a finite number > 0 (metres), got "
                         f"{_show(target_size)}")
    return float(target_size)


def _packaged(arm: str) -> str | None:
    """The name of the packaged arm that `arm` names (its name, or its MJCF file in the
    package's assets), or None."""
    if arm in asset_names():
        return arm
    try:
        path = Path(arm).expanduser()
        mine = data_dir("assets") / path.name
        if path.suffix == ".xml" and path.is_file() and mine.is_file() and path.samefile(mine):
            return path.stem
    except (RuntimeError, OSError):  # `~nosuchuser/a.xml`: env.arm's own check names it
        pass
    return None


class ArmReachEnv(gymnasium.Env):
    """`render_mode="rgb_array"` needs OpenGL (MUJOCO_GL=egl); with rendering disabled the
    environment offers no render mode, so that Gymnasium's checker does not ask for one."""
    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, arm: str | os.PathLike | None = None, target: Any = None,
                 targets: str | None = None, target_size: float | None = None,
                 config: str | os.PathLike | dict | None = None, max_steps: int | None = None,
                 render_mode: str | None = None):
        """`arm` (default arm_2dof) and `max_steps` override the config's env.arm and
        env.max_steps, checked as `--set` values are; `target` ([x, y] or [x, y, z] in metres,
        within the arm's reach of its base; in the plane of a planar arm, which [x, y] puts it
        in) and `targets` ("train", the default, or "test") are exclusive. `target_size` (a
        radius in metres; default the config's curriculum.s_min) must leave the fingertip room
        to start outside every target. `config` is a packaged config name, a YAML path or a
        dict; without one, a packaged arm with a packaged config of its name (`arm_6dof`,
        `jaco`) takes that config (its S_min and target layout), any other arm the default."""
        from arm_reach.render import _disabled, _gl_backend
        if _disabled(_gl_backend()):
            self.metadata = {**self.metadata, "render_modes": []}
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            allowed = ("allowed are None and 'rgb_array'" if self.metadata["render_modes"] else
                       f"no mode renders with MUJOCO_GL={_gl_backend()}: 'rgb_array' (and "
                       "'human', which gymnasium.make builds on it) needs OpenGL "
                       "(MUJOCO_GL=egl); allowed here is None")
            raise ValueError(f"render_mode: {allowed}, got {_show(render_mode)}")
        if arm is not None:
            if not isinstance(arm, (str, os.PathLike)):
                raise TypeError(f"arm: expected an arm name (e.g. 'arm_2dof') or a path to an "
                                f"MJCF file, got {_show(arm)}")
            if not os.fspath(arm).strip():
                raise ValueError(f"arm: expected an arm name (e.g. 'arm_2dof') or a path to an "
                                 f"MJCF file, got {_show(arm)}")
        if config is not None and not isinstance(config, (str, os.PathLike, dict)):
            raise TypeError(f"config: expected a packaged config name (e.g. 'smoke'), a path to "
                            f"a YAML file or a dict, got {_show(config)}")
        if target is not None and targets is not None:
            raise ValueError("target and targets: give one (a fixed target, or the layout's "
                             "'train' or 'test' targets), got both")
        if targets is not None and (not isinstance(targets, str)
                                    or targets not in ("train", "test")):
            raise ValueError(f"targets: allowed are 'train', 'test', got {_show(targets)}")
        size = None if target_size is None else _check_target_size(target_size)
        if target is not None:
            xyz = _numbers(target)
            expected = f"target: expected [x, y] or [x, y, z] in metres, got {_show(target)}"
            if xyz is None:
                raise TypeError(expected)
            xyz = xyz.ravel()
            if xyz.shape not in ((2,), (3,)) or not np.isfinite(xyz).all():
                raise ValueError(expected)
        if isinstance(max_steps, np.generic) or (isinstance(max_steps, np.ndarray)
                                                 and max_steps.ndim == 0):
            max_steps = max_steps.item()
        if max_steps is not None and not isinstance(max_steps, int | float):  # (a Fraction)
            raise TypeError(f"max_steps: must be an integer >= 1, got {_show(max_steps)}")
        if isinstance(max_steps, float) and not np.isfinite(max_steps):
            raise ValueError(f"max_steps: must be an integer >= 1, got {float(max_steps)}")
        overrides = [f"env.{k}={json.dumps(v)}"
                     for k, v in (("arm", None if arm is None else os.fspath(arm)),
                                  ("max_steps", max_steps)) if v is not None]
        name = None if arm is None else _packaged(os.fspath(arm))
        if config is None and name is not None and (data_dir("configs") / f"{name}.yaml").is_file():
            config = name  # not the 2-DoF arm's targets and sizes on another arm
        cfg = load_config(config, overrides)
        env_cfg = cfg.env
        self._env = make_env(env_cfg.arm, seed=0, config=env_cfg)
        self.metadata = {**self.metadata, "render_fps": 1 / env_cfg.control_timestep}
        physics = self._env.physics
        if render_mode == "rgb_array":  # render() draws the camera every packaged arm has
            from arm_reach.render import check_camera
            check_camera(physics.model.ptr, "top", "render_mode='rgb_array' (it renders the "
                         "camera 'top')")
        if target is not None:
            self._targets = self._check_target(physics, xyz)[None]
        else:
            train, test = target_layout(physics, cfg.layout)
            self._targets = test if targets == "test" else train
        self._size = cfg.curriculum.s_min if size is None else size
        check_target_size(physics, self._targets, self._size,
                          "curriculum.s_min" if size is None else "target_size")
        n_obs, n_act = self._env.dims
        # sines and cosines lie in [-1, 1]; distance / reach (and size / reach) in [0, inf)
        low, high = -np.ones(n_obs, np.float32), np.ones(n_obs, np.float32)
        tail = 2 if env_cfg.observe_size else 1
        low[-tail:], high[-tail:] = 0.0, np.inf
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (n_act,), np.float32)
        self.render_mode = render_mode
        self._renderer = None
        self._needs_reset = True

    @staticmethod
    def _check_target(physics, xyz: np.ndarray) -> np.ndarray:
        """[x, y] or [x, y, z] -> [x, y, z], refused off a planar arm's plane or out of reach."""
        base, reach = physics.base_position(), physics.reach
        planar = physics.target_frame == "polar"
        if len(xyz) == 2:  # a planar arm's plane passes through its base
            xyz = np.append(xyz, base[2] if planar else 0.0)
        if planar and abs(xyz[2] - base[2]) > _TOLERANCE:
            raise ValueError(f"target: this arm is planar, so its targets lie in its plane "
                             f"z = {base[2]:g}; allowed is [x, y] or [x, y, {base[2]:g}], got "
                             f"{_show(xyz)}")
        d = float(np.linalg.norm(xyz - base))
        if d > reach + _TOLERANCE:
            raise ValueError(f"target: {_show(xyz)} lies {d:.3f} m from the arm's base at "
                             f"{np.round(base, 3).tolist()}, beyond its reach of {reach:.3f} m; "
                             f"allowed is a point within {reach:.3f} m of the base")
        return xyz

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """`seed`: None or an integer in [0, 2**32 - 1]; `options`: none are taken (None or
        {})."""
        if seed is not None:
            if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
                raise TypeError(f"seed: must be None or an integer in [0, 2**32 - 1], got "
                                f"{_show(seed)}")
            if not 0 <= seed <= MAX_SEED:
                raise ValueError(f"seed: must be None or an integer in [0, 2**32 - 1], got "
                                 f"{_show(seed)}")
            seed = int(seed)
        if options is not None and (not isinstance(options, dict) or options):
            raise ValueError(f"options: this environment takes no reset options; allowed are "
                             f"None, {{}}, got {_show(options)}")
        super().reset(seed=seed)
        if seed is not None:
            self._env.task.reseed(seed)
        i = int(self.np_random.integers(len(self._targets)))
        self._env.task.target_position = self._targets[i]
        self._env.task.target_size = self._size
        ts = self._env.reset()
        self._needs_reset = False
        return ts.observation["observation"].astype(np.float32), {"target_index": i}

    def step(self, action):
        """`action`: finite numbers, shaped as `action_space.shape`; values outside [-1, 1]
        are clipped to it (by the task), so 5.0 moves a servo as far as 1.0 does. Call
        `reset()` first, and again once an episode is terminated or truncated."""
        if self._needs_reset:
            raise ResetNeeded("step: call reset() first (before the first step, and after an "
                              "episode is terminated or truncated)")
        shape = self.action_space.shape
        a = _numbers(action)
        if a is None:
            raise TypeError(f"action: expected numbers in an array of shape {shape} "
                            f"(action_space.shape), got {_show(action)}")
        if a.shape != shape:
            raise ValueError(f"action: expected shape {shape} (action_space.shape), got shape "
                             f"{a.shape}: {_show(action)}")
        if not np.isfinite(a).all():
            raise ValueError(f"action: must be finite numbers (values outside [-1, 1] are "
                             f"clipped to it), got {_show(action)}")
        ts = self._env.step(a)
        terminated = bool(ts.last() and ts.discount == 0.0)
        truncated = bool(ts.last() and not terminated)
        self._needs_reset = terminated or truncated
        obs = ts.observation["observation"].astype(np.float32)
        return obs, float(ts.reward), terminated, truncated, {"is_success": terminated}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from arm_reach.render import make_renderer
        if self._renderer is None:
            self._renderer = make_renderer(self._env.physics.model.ptr, 480)
        self._renderer.update_scene(self._env.physics.data.ptr, camera="top")
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


if "ArmReach-v0" not in gymnasium.registry:
    # without gymnasium's passive checker: in gymnasium 1.4 a first reset() that the
    # environment refuses (a bad seed) leaves it broken, and the next step() fails inside it.
    # The tests run gymnasium's full check_env on the environment instead.
    gymnasium.register(id="ArmReach-v0", entry_point="arm_reach.gym:ArmReachEnv",
                       disable_env_checker=True)
