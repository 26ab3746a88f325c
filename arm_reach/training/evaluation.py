"""Noise-free evaluation at S_min over fixed, seeded start poses (SPEC section 8).

One environment per target, stepped in lockstep so the actor runs once per step for all.
Evaluation steps are not learning steps: nothing here touches a memory or an optimiser.
By default the steps run on raw MuJoCo, as the batched training engine's do (`engine=
"batched"`), the episode starts through dm_control; `engine="reference"` steps each
dm_control `Environment`, and `tests/test_batched.py` checks that the two agree.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from arm_reach.agents import DDPG
from arm_reach.config import Config
from arm_reach.env import make_env
from arm_reach.env.raw import RawArms


class Evaluator:
    def __init__(self, config: Config, targets: dict[str, np.ndarray]):
        self.config = config
        self.sets = {name: len(t) for name, t in targets.items()}
        self.targets = np.concatenate(list(targets.values()))
        seq = np.random.SeedSequence(config.evaluation.seed)
        self.seeds = seq.generate_state(len(self.targets))  # one fixed start pose per target
        self.envs = [make_env(config.env.arm, seed=0, config=config.env) for _ in self.targets]

    def run(self, agent: DDPG, on_done: Callable[[int, int], None] | None = None,
            engine: str = "batched") -> dict:
        """Per set: success fraction and mean steps of the successful episodes.
        `on_done(finished, total)` whenever episodes finish."""
        if engine not in ("batched", "reference"):
            raise ValueError(f"engine: 'batched' or 'reference', got {engine!r}")
        envs, size = self.envs, self.config.curriculum.s_min
        obs = []
        for env, target, seed in zip(envs, self.targets, self.seeds):
            env.task.reseed(int(seed))
            env.task.target_position, env.task.target_size = target, size
            obs.append(env.reset().observation["observation"])
        obs = np.array(obs)
        active = np.ones(len(envs), bool)
        success = np.zeros(len(envs), bool)
        steps = np.zeros(len(envs), int)
        step = self._raw_steps(obs, size) if engine == "batched" else None
        while active.any():
            idx = np.flatnonzero(active)
            actions = agent.act(obs[idx])
            if step is not None:
                ended, reached = step(idx, actions, steps)
                active[idx[ended]] = False
                success[idx[ended]] = reached[ended]
            else:
                for i, a in zip(idx, actions):
                    ts = envs[i].step(a)
                    obs[i] = ts.observation["observation"]
                    steps[i] += 1
                    if ts.last():
                        active[i] = False
                        success[i] = ts.discount == 0.0
            if on_done is not None and not active[idx].all():
                on_done(int((~active).sum()), len(envs))
        out, start = {}, 0
        for name, n in self.sets.items():
            s, k = success[start:start + n], steps[start:start + n]
            out[f"{name}_success"] = float(s.mean())
            out[f"{name}_steps"] = float(k[s].mean()) if s.any() else float("nan")
            out[f"{name}_per_target"] = s.astype(int).tolist()
            start += n
        return out

    def _raw_steps(self, obs: np.ndarray, size: float) -> Callable:
        """A step of the environments `idx` on raw MuJoCo, as `Environment.step` would take it
        (the task's `before_step`, the physics, the observation written into `obs`, `steps`
        counted): returns (ended, reached), one each for `idx`."""
        group = RawArms(self.envs, obs.shape[1])
        for i in range(len(self.envs)):
            group.start(i, obs[i])
        max_steps = self.config.env.max_steps

        def step(idx: np.ndarray, actions, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            a = np.asarray(actions, float)
            if not np.isfinite(a).all():  # as the task's before_step refuses them
                raise ValueError("action: finite numbers in [-1, 1], one per joint; the actor "
                                 "gave a non-finite one")
            obs[idx], dist = group.step(idx, np.clip(a, -1.0, 1.0))
            reached = dist <= size
            steps[idx] += 1
            ended = reached | (steps[idx] >= max_steps)
            for i in idx[ended]:  # dm_control's PhysicsError, as its step raises it: the
                group.check(i)  # callers add what it means, once
            return ended, reached
        return step
