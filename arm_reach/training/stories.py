"""Algorithm 1 of the paper: stories of episodes of steps, with the target size controller
and the main / local memories. One code path for both conditions: the baseline is the
controller with S_max = S_min, so all its episodes run at S_min and reach both memories.

A run is a generator: each story asks for its episodes one at a time, by yielding an
`Episode` request (answered with `(success, steps)`), so that the steps of an episode can be
run by the reference loop here (`run_episode`, one member on its dm_control environment,
driven by `drive`) or by the batched engine of `training.batched` (all members of a lockstep
group, or one run, stepped together). `run_episode` is itself a generator of the two agent
calls of a step, `Act(obs)` (answered with the actor's noise-free action) and `Learn(batch)`.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from arm_reach.agents.ddpg import MemberView
from arm_reach.config import Config, EnvConfig
from arm_reach.curriculum import TargetSizeController
from arm_reach.env import ReachEnvironment
from arm_reach.env.task import reward
from arm_reach.memory import Batch, ReplayMemory
from arm_reach.training.recording import EpisodeTrace


class Act(NamedTuple):
    """The member needs the actor's noise-free action for `obs`."""
    obs: np.ndarray


class Learn(NamedTuple):
    """The member asks for one DDPG update on `batch` (sampled from its local memory)."""
    batch: Batch


class Episode(NamedTuple):
    """The member runs one episode at target radius `size`, with exploration half-width
    `sigma`; its transitions go to R_L, and to R_M too when `to_main`. With `trace`, the joint
    angles after every step are recorded into it."""
    size: float
    to_main: bool
    sigma: float
    trace: EpisodeTrace | None = None


Steps = Generator["Act | Learn", "np.ndarray | None", tuple[bool, int]]
Requests = Generator[Episode, "tuple[bool, int] | None", object]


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

    def sigma(self, story_episodes: int) -> float:
        """Exploration half-width: linear from sigma_start to sigma_end over sigma_episodes,
        counted over the run or, with `sigma_schedule: story`, over the story's
        `story_episodes` episodes so far."""
        a = self.config.agent
        done = self.episodes_done if a.sigma_schedule == "run" else story_episodes
        frac = min(done / a.sigma_episodes, 1.0)
        return a.sigma_start + frac * (a.sigma_end - a.sigma_start)

    def start(self, episode: Episode) -> np.ndarray:
        """The environment reset for `episode` (its target size), the start pose put in its
        trace: the first observation. Both engines start an episode this way."""
        self.env.task.target_size = episode.size
        obs = self.env.reset().observation["observation"]
        if episode.trace is not None:
            episode.trace.qpos.append(self.env.physics.data.qpos.copy())
        return obs

    def noise(self, sigma: float) -> np.ndarray:
        """One step's exploration noise, uniform in [-sigma, sigma] per joint (SPEC section 7)."""
        return self.noise_rng.uniform(-sigma, sigma, self.agent.action_dim)


def relabel(batch: Batch, size, config: EnvConfig) -> Batch:
    """`batch` with reward and terminal recomputed for target radius `size` (a number, or one
    per member shaped to broadcast against the batch, e.g. (M, 1)): the `memory.relabel_size`
    variant, not the paper's method."""
    reached = batch.distance <= size
    return batch._replace(reward=reward(reached, config).astype(np.float32),
                          terminal=reached.astype(np.float32))


def run_episode(learner: Learner, episode: Episode) -> Steps:
    """The reference step loop of one episode, learning after every step. Returns
    (success, steps)."""
    env, cfg, mem = learner.env, learner.config.agent, learner.config.memory
    size, sigma, trace = episode.size, episode.sigma, episode.trace
    obs = learner.start(episode)
    steps, success = 0, False
    while True:
        action = yield Act(obs)
        action = np.clip(action + learner.noise(sigma), -1, 1)
        ts = env.step(action)
        next_obs = ts.observation["observation"]
        terminal = ts.discount == 0.0  # a reach; a time-limit end keeps discount 1
        dist = env.physics.finger_to_target_distance()
        learner.local.add(obs, action, ts.reward, next_obs, terminal, dist)
        if episode.to_main:
            learner.main.add(obs, action, ts.reward, next_obs, terminal, dist)
        if len(learner.local) >= cfg.batch_size:
            batch = learner.local.sample(cfg.batch_size, learner.sample_rng)
            if mem.relabel_size:
                batch = relabel(batch, size, learner.config.env)
            yield Learn(batch)
        steps += 1
        obs = next_obs
        if trace is not None:
            trace.qpos.append(env.physics.data.qpos.copy())
        if ts.last():
            success = terminal
            break
    return success, steps


@dataclass
class StoryResult:
    episodes: int
    steps: int
    solved: bool
    reliability: float  # success rate of the fine-tune episodes (NaN when unsolved)
    traces: list[EpisodeTrace] = field(default_factory=list)


def run_story(learner: Learner, story: int, target: np.ndarray,
              on_episode: Callable[[dict], None] | None = None) -> Requests:
    """Story number `story` (from 1): a fixed target position, episodes until the fine-tune
    phase ends."""
    rec = learner.config.recording
    recording = story in rec.stories
    traces: list[EpisodeTrace] = []
    learner.env.task.target_position = target  # assign a new position to the target
    learner.local.copy_from(learner.main)  # replace the local memory by the main memory
    controller = TargetSizeController(learner.config.curriculum, learner.config.story)
    while not controller.done:
        phase = controller.phase
        size = controller.next_size()  # eq. 2: init / grow / shrink / fine-tune
        noise = learner.sigma(controller.episode)
        trace = None
        if recording and controller.episode % rec.every == 0:
            trace = EpisodeTrace(target_position=np.array(target, float), target_size=size)
        to_main = controller.at_min()
        every = learner.config.memory.main_episodes == "all"
        success, n = yield Episode(size, to_main and every, noise, trace)
        if to_main and not every and success:  # the variant: R_M takes reached episodes only
            learner.main.append_last(learner.local, n)
        learner.episodes_done += 1
        learner.cum_steps += n
        controller.record(success, n)
        if trace is not None:
            trace.success = success
            trace.caption = (f"story {story}, episode {controller.episode}: {phase}, "
                             f"T_S {size:.3f} m, {'reached' if success else 'not reached'}")
            traces.append(trace)
        if on_episode is not None:
            on_episode({"story": story, "episode": controller.episode - 1,
                        "target_size": round(size, 9), "success": int(success), "steps": n,
                        "phase": phase, "cum_steps": learner.cum_steps,
                        "noise": round(noise, 9)})
    return StoryResult(controller.episode, controller.steps, controller.solved,
                       controller.reliability, traces)


def _run(gen: Generator, answer: Callable) -> object:
    """Run a generator to its end, answering each request with `answer(request)`; if an
    answer fails, the generator is closed (its run's lock and files let go of) before the
    error goes on."""
    reply = None
    try:
        while True:
            reply = answer(gen.send(reply))
    except StopIteration as stop:
        return stop.value
    finally:
        gen.close()


def drive_steps(steps: Steps, agent) -> tuple[bool, int]:
    """Run one episode's step loop against `agent` (a one-member DDPG)."""
    def answer(req: Act | Learn) -> np.ndarray | None:
        if isinstance(req, Act):
            return agent.act(req.obs)
        agent.update(req.batch)
        return None
    return _run(steps, answer)


def drive(requests: Requests, learner: Learner) -> object:
    """Run one member's run (or story) to its end on the reference step loop."""
    agent = learner.agent.agent
    return _run(requests, lambda ep: drive_steps(run_episode(learner, ep), agent))
