"""A Gymnasium face over the same dm_control task, so other libraries can train on it.

    import gymnasium as gym, arm_reach.gym
    env = gym.make("ArmReach-v0", arm="arm_2dof", target=[0.1, 0.05, 0.0])   # a fixed target
    env = gym.make("ArmReach-v0", arm="arm_2dof", targets="train")           # the layout

Reaching the target is `terminated`; the time limit is `truncated` (it is not terminal).
"""

from __future__ import annotations

import json
import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from arm_reach.config import load_config
from arm_reach.env import make_env, target_layout


class ArmReachEnv(gymnasium.Env):
    """`render_mode="rgb_array"` needs OpenGL (MUJOCO_GL=egl); with rendering disabled the
    environment offers no render mode, so that Gymnasium's checker does not ask for one."""
    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, arm: str | None = None, target: Any = None, targets: str | None = None,
                 target_size: float | None = None, config: str | None = None,
                 max_steps: int | None = None, render_mode: str | None = None):
        """`arm` (default arm_2dof) and `max_steps` override the config's env.arm and
        env.max_steps, checked as `--set` values are; `target` ([x, y] or [x, y, z] in metres)
        and `targets` ("train", the default, or "test") are exclusive."""
        from arm_reach.render import _disabled, _gl_backend
        if _disabled(_gl_backend()):
            self.metadata = {**self.metadata, "render_modes": []}
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: allowed here are {self.metadata['render_modes']} "
                             f"(MUJOCO_GL={_gl_backend()}), got {render_mode!r}")
        overrides = [f"env.{k}={json.dumps(v.item() if isinstance(v, np.generic) else v)}"
                     for k, v in (("arm", None if arm is None else str(arm)),
                                  ("max_steps", max_steps)) if v is not None]
        cfg = load_config(config, overrides)
        env_cfg = cfg.env
        if target is not None and targets is not None:
            raise ValueError("target and targets: give one (a fixed target, or the layout's "
                             "'train' or 'test' targets), got both")
        if targets not in (None, "train", "test"):
            raise ValueError(f"targets: allowed are 'train', 'test', got {targets!r}")
        if target_size is not None and not (math.isfinite(target_size) and target_size > 0):
            raise ValueError(f"target_size: must be a finite number > 0 (metres), got "
                             f"{target_size!r}")
        self._env = make_env(env_cfg.arm, seed=0, config=env_cfg)
        physics = self._env.physics
        if target is not None:
            xyz = np.asarray(target, float).ravel()
            if xyz.shape not in ((2,), (3,)) or not np.isfinite(xyz).all():
                raise ValueError(f"target: expected [x, y] or [x, y, z] in metres, got {target!r}")
            self._targets = np.append(xyz, 0.0)[None, :3] if len(xyz) == 2 else xyz[None]
        else:
            train, test = target_layout(physics, cfg.layout)
            self._targets = test if targets == "test" else train
        self._size = cfg.curriculum.s_min if target_size is None else float(target_size)
        n_obs = self._env.observation_spec()["observation"].shape[0]
        n_act = self._env.action_spec().shape[0]
        # sines and cosines lie in [-1, 1]; distance / reach (and size / reach) in [0, inf)
        low, high = -np.ones(n_obs, np.float32), np.ones(n_obs, np.float32)
        tail = 2 if env_cfg.observe_size else 1
        low[-tail:], high[-tail:] = 0.0, np.inf
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (n_act,), np.float32)
        self.render_mode = render_mode
        self._renderer = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._env.task.reseed(seed)
        i = int(self.np_random.integers(len(self._targets)))
        self._env.task.target_position = self._targets[i]
        self._env.task.target_size = self._size
        ts = self._env.reset()
        return ts.observation["observation"].astype(np.float32), {"target_index": i}

    def step(self, action):
        ts = self._env.step(np.asarray(action, float))
        terminated = bool(ts.last() and ts.discount == 0.0)
        truncated = bool(ts.last() and not terminated)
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
    gymnasium.register(id="ArmReach-v0", entry_point="arm_reach.gym:ArmReachEnv")
