"""Algorithm 1 of the paper: stories of episodes of steps, with the target size controller
and the main / local memories. One code path for both conditions: the baseline is the
controller with S_max = S_min, so all its episodes run at S_min and reach both memories.

The loop is a generator: at its two agent calls it yields a request, `Act(obs)` (answered with
the actor's noise-free action) and `Learn(batch)` (answered once the update is done), so that
one driver can run one member (`train`) or many in lockstep with one batched agent
(`training.lockstep`). `drive` runs a single member.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from arm_reach.agents.ddpg import MemberView
from arm_reach.config import Config
from arm_reach.curriculum import TargetSizeController
from arm_reach.env import ReachEnvironment
from arm_reach.memory import Batch, ReplayMemory
from arm_reach.training.recording import EpisodeTrace


class Act(NamedTuple):
    """The member needs the actor's noise-free action for `obs`."""
    obs: np.ndarray


class Learn(NamedTuple):
    """The member asks for one DDPG update on `batch` (sampled from its local memory)."""
    batch: Batch


Requests = Generator["Act | Learn", "np.ndarray | None", object]


@dataclass
class Learner:
    """What learns and what it learns from: agent, memories, environment, random streams."""
    config: Config
    env: ReachEnvironment
    agent: MemberView  # this member's actions and state; updates go through the driver
    main: ReplayMemory  # R_M
    local: ReplayMemory  # R_L
    noise_rng: np.random.Generator
    sample_rng: np.random.Generator
    episodes_done: int = 0  # over the whole run: drives the exploration schedule
    cum_steps: int = 0  # learning steps over the whole run

    def sigma(self) -> float:
        """Exploration half-width: linear from sigma_start to sigma_end over sigma_episodes."""
        a = self.config.agent
        frac = min(self.episodes_done / a.sigma_episodes, 1.0)
        return a.sigma_start + frac * (a.sigma_end - a.sigma_start)


def run_episode(learner: Learner, size: float, to_main: bool,
                trace: EpisodeTrace | None = None) -> Requests:
    """One episode at target size `size`, learning after every step. Returns (success, steps).
    With `trace`, the joint angles after every step are recorded into it."""
    env, cfg = learner.env, learner.config.agent
    env.task.target_size = size
    obs = env.reset().observation["observation"]
    if trace is not None:
        trace.qpos.append(env.physics.data.qpos.copy())
    sigma = learner.sigma()
    n_act = learner.agent.action_dim
    steps, success = 0, False
    while True:
        action = yield Act(obs)
        action = np.clip(action + learner.noise_rng.uniform(-sigma, sigma, n_act), -1, 1)
        ts = env.step(action)
        next_obs = ts.observation["observation"]
        terminal = ts.discount == 0.0  # a reach; a time-limit end keeps discount 1
        learner.local.add(obs, action, ts.reward, next_obs, terminal)
        if to_main:
            learner.main.add(obs, action, ts.reward, next_obs, terminal)
        if len(learner.local) >= cfg.batch_size:
            yield Learn(learner.local.sample(cfg.batch_size, learner.sample_rng))
        steps += 1
        obs = next_obs
        if trace is not None:
            trace.qpos.append(env.physics.data.qpos.copy())
        if ts.last():
            success = terminal
            break
    learner.episodes_done += 1
    learner.cum_steps += steps
    return success, steps


@dataclass
class StoryResult:
    episodes: int
    steps: int
    solved: bool
    traces: list[EpisodeTrace] = field(default_factory=list)


def run_story(learner: Learner, story: int, target: np.ndarray,
              on_episode: Callable[[dict], None] | None = None) -> Requests:
    """One story: a fixed target position, episodes until the fine-tune phase ends."""
    rec = learner.config.recording
    recording = story in rec.stories
    traces: list[EpisodeTrace] = []
    learner.env.task.target_position = target  # assign a new position to the target
    learner.local.copy_from(learner.main)  # replace the local memory by the main memory
    controller = TargetSizeController(learner.config.curriculum, learner.config.story)
    steps = 0
    while not controller.done:
        phase = controller.phase
        size = controller.next_size()  # eq. 2: init / grow / shrink / fine-tune
        noise = learner.sigma()
        trace = None
        if recording and controller.episode % rec.every == 0:
            trace = EpisodeTrace(target_position=np.array(target, float), target_size=size)
        success, n = yield from run_episode(learner, size, to_main=controller.at_min(),
                                            trace=trace)
        controller.record(success)
        steps += n
        if trace is not None:
            trace.success = success
            trace.caption = (f"story {story + 1}, episode {controller.episode}: {phase}, "
                             f"T_S {size:.3f} m, {'reached' if success else 'not reached'}")
            traces.append(trace)
        if on_episode is not None:
            on_episode({"story": story, "episode": controller.episode - 1,
                        "target_size": round(size, 9), "success": int(success), "steps": n,
                        "phase": phase, "cum_steps": learner.cum_steps,
                        "noise": round(noise, 9)})
    return StoryResult(controller.episode, steps, controller.solved, traces)


def drive(requests: Requests, agent) -> object:
    """Run one member's generator to its end against `agent` (a one-member DDPG)."""
    reply = None
    try:
        while True:
            req = requests.send(reply)
            if isinstance(req, Act):
                reply = agent.act(req.obs)
            else:
                agent.update(req.batch)
                reply = None
    except StopIteration as stop:
        return stop.value
