"""A training run: stories over the shuffled training targets, evaluation, and the run
directory (SPEC section 8). Resumable from the checkpoint written at every story boundary.

run_dir/
  config.yaml          the resolved config
  episodes.csv         one row per episode
  stories.csv          one row per story
  checkpoint.pt        everything needed to resume after the last finished story
  checkpoints/story_NNNN.pt   the agent after each story
  recordings/story_NNNN.npz   joint trajectories of recorded episodes (config `recording`)
  agent.pt             the final agent (written when the run is complete)
  metrics.json         the final evaluation
  progress.json        where the run stands, within its story too (`Progress`)

Stories are numbered from 1 wherever a person reads them: the CSVs, the file names, the
progress lines, the figures, `recording.stories` and `arm-reach video --story`.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from arm_reach.agents import DDPG
from arm_reach.agents.ddpg import (
    MemberView,
    check_device,
    check_fits_memory,
    check_update,
    load_agent,
    save_agent,
)
from arm_reach.config import (
    Config,
    ConfigError,
    MachineLacks,
    checked_config,
    describe,
    differences,
    dump_config,
    to_dict,
)
from arm_reach.env import (
    check_model,
    check_target_size,
    load_physics,
    make_env,
    model_digest,
    target_layout,
)
from arm_reach.errors import RunExistsError, unstable_said
from arm_reach.io import (
    EPISODE_COLUMNS,
    STORY_COLUMNS,
    atomic_torch_save,
    atomic_write_text,
    check_out,
    drop_stale_temporaries,
    json_safe,
    load_torch,
    read_csv,
    run_lock,
    user_path,
    write_csv,
)
from arm_reach.memory import MemoryBank, ReplayMemory
from arm_reach.resources import arm_key, asset_names, physical_memory, resolve_arm
from arm_reach.training.batched import drive_batched
from arm_reach.training.evaluation import Evaluator
from arm_reach.training.recording import save_traces
from arm_reach.training.rundir import (
    check_agent_of_run,
    check_new_name,
    load_run_config,
    run_config,
    run_name,
)
from arm_reach.training.stories import Learner, Requests, drive, run_story

log = logging.getLogger(__name__)


def _seeds(seed: int) -> dict[str, int]:
    names = ("order", "env", "noise", "sample", "torch")
    children = np.random.SeedSequence(seed).spawn(len(names))
    return {n: int(c.generate_state(1)[0]) for n, c in zip(names, children)}


def torch_seed(config: Config) -> int:
    """The seed of the run's network initialisation."""
    return _seeds(config.seed)["torch"]


def build_learner(config: Config, agent: MemberView | None = None,
                  memories: tuple[ReplayMemory, ReplayMemory] | None = None) -> Learner:
    """Environment, memories and random streams of a run; `agent` is its member of a shared
    multi-member agent (lockstep), or None for an agent of its own; `memories` its (main,
    local) rows of a group's memory banks, or None for memories of its own."""
    check_device(config.agent)
    seeds = _seeds(config.seed)
    env = make_env(config.env.arm, seed=seeds["env"], config=config.env)
    obs_dim, n_act = env.dims
    if agent is None:
        agent = DDPG(obs_dim, n_act, config.agent, seed=seeds["torch"]).member(0)
    elif (agent.obs_dim, agent.action_dim) != (obs_dim, n_act):
        raise ValueError(f"agent of shape ({agent.obs_dim}, {agent.action_dim}) cannot drive "
                         f"arm {config.env.arm} ({obs_dim}, {n_act})")
    if memories is None:
        memories = tuple(ReplayMemory(config.memory.capacity, obs_dim, n_act) for _ in range(2))
    return Learner(config=config, env=env, agent=agent, main=memories[0], local=memories[1],
                   noise_rng=np.random.default_rng(seeds["noise"]),
                   sample_rng=np.random.default_rng(seeds["sample"]))


def story_order(config: Config, n_targets: int) -> np.ndarray:
    """Training targets in the run's shuffled order, cut to `story.count`."""
    order = np.random.default_rng(_seeds(config.seed)["order"]).permutation(n_targets)
    return order[: config.stories]


def check_memory(config: Config, members: int = 1, replay: bool = True) -> None:
    """Refuse, before anything is allocated, what this machine's memory cannot hold for
    `members` runs of `config` (a lockstep group shares one agent): the networks
    (`agent.hidden`), with `replay` the two replay memories (`memory.capacity`), and the
    evaluation's environments, one per evaluated target (`layout`)."""
    env = make_env(config.env.arm, seed=0, config=config.env)
    obs_dim, action_dim = env.dims
    check_fits_memory(obs_dim, action_dim, config.agent, members)
    total, ev = physical_memory(), config.evaluation
    cap = config.memory.capacity
    per_slot = 2 * members * MemoryBank.transition_bytes(obs_dim, action_dim)  # 2 memories a run
    memories = cap * per_slot
    if replay and total is not None and memories > total:  # numpy takes it, fails hours later
        most = total // per_slot
        runs = f"{members} runs at once" if members > 1 else "1 run"
        raise MachineLacks(f"memory.capacity: {runs} x 2 replay memories of {cap:,} "
                          f"transitions need {memories / 2**30:,.1f} GiB, more than this "
                          f"machine's {total / 2**30:.1f} GiB; allowed are at most {most:,}")
    counts = {name: getattr(config.layout, name).size for name in ("train", "test")
              if ev.every and getattr(ev, name)}
    if total is None or not counts:
        return
    model, data = env.physics.model.ptr, env.physics.data.ptr
    need = (model.nbuffer + data.nbuffer) * sum(counts.values()) * members  # at the least
    if need > total:
        name = max(counts, key=counts.get)
        t = getattr(config.layout, name)
        raise MachineLacks(
            f"layout.{name}: {counts[name]:,} targets ({len(t.radii)} radii x {t.azimuths} "
            f"azimuths x {len(t.elevations_deg)} elevations), and evaluation holds one "
            f"environment of arm {config.env.arm} per target evaluated: at least "
            f"{need / 2**30:,.1f} GiB, more than this machine's {total / 2**30:.1f} GiB; "
            f"allowed are fewer targets, or evaluation.{name}: false")


def check_sizes(config: Config) -> None:
    """Refuse, before anything is written, a target radius at which the run's first episode
    would find no start pose: the largest the curriculum sets on its training targets, and
    S_min on the targets evaluated."""
    physics = load_physics(config.env.arm)
    train, test = target_layout(physics, config.layout)
    c = config.curriculum
    largest = ("curriculum.s_min", c.s_min) if c.condition == "baseline" else ("curriculum.s_max",
                                                                               c.s_max)
    check_target_size(physics, train[story_order(config, len(train))], largest[1], largest[0])
    ev = config.evaluation
    for on, targets in ((ev.train, train), (ev.test, test)):  # evaluated at S_min, every one
        if ev.every and on:
            check_target_size(physics, targets, c.s_min, "curriculum.s_min")


def _state(learner: Learner, next_story: int, wall_s: float) -> dict:
    return {"next_story": next_story, "agent": learner.agent.state_dict(),
            "main": learner.main.state_dict(),
            "noise_rng": learner.noise_rng.bit_generator.state,
            "sample_rng": learner.sample_rng.bit_generator.state,
            "env_random": learner.env.task.random.get_state(),
            "episodes_done": learner.episodes_done, "cum_steps": learner.cum_steps,
            "wall_s": wall_s}


def _restore(learner: Learner, state: dict) -> None:
    learner.agent.load_state_dict(state["agent"])
    learner.main.load_state_dict(state["main"])
    learner.noise_rng.bit_generator.state = state["noise_rng"]
    learner.sample_rng.bit_generator.state = state["sample_rng"]
    learner.env.task.random.set_state(state["env_random"])
    learner.episodes_done, learner.cum_steps = state["episodes_done"], state["cum_steps"]


def _kept(run_dir: Path, state: dict) -> tuple[list[dict], list[dict]]:
    """The rows of a run's episodes.csv and stories.csv up to the checkpoint's story (those a
    resume from it keeps), checked against it: every story up to it, and as many episodes as
    it counts (a row removed or a file edited by hand is refused, not silently lost)."""
    start = state["next_story"]
    kept = []
    for name, columns in (("episodes.csv", EPISODE_COLUMNS), ("stories.csv", STORY_COLUMNS)):
        path = run_dir / name
        rows = read_csv(path, list(columns), kinds=columns)
        kept.append([r for r in rows if int(r["story"]) <= start])
    episodes, stories = kept
    numbers = [int(r["story"]) for r in stories]
    if numbers != list(range(1, start + 1)):
        raise ValueError(f"{run_dir}/stories.csv: holds {len(numbers)} rows for stories 1-{start}"
                         f", but checkpoint.pt was written after story {start}, one row a story; "
                         "rows were removed or the file was edited. Put it back as it was, or "
                         "train a new run with --out")
    if len(episodes) != state["episodes_done"]:
        raise ValueError(f"{run_dir}/episodes.csv: holds {len(episodes)} episodes of stories "
                         f"1-{start}, but checkpoint.pt counts {state['episodes_done']}; rows were "
                         "removed or the file was edited. Put it back as it was, or train a new "
                         "run with --out")
    return episodes, stories


def _same_model(then: object, now: dict) -> bool:
    """Whether a file's `model` entry (`then`) names the model `now`, under the same MuJoCo."""
    return isinstance(then, dict) and (then.get("mujoco"), then.get("digest")) == (
        now["mujoco"], now["digest"])


def moved_arm(run_dir: Path, config: Config, arm: str) -> Config:
    """The config of the run in `run_dir` (`config`, its config.yaml's) with its MJCF file
    moved to `arm` (a run copied off a cluster), for `train(..., resume=True)`, which then
    rewrites config.yaml: refused unless `arm` compiles to the model its last checkpoint was
    trained on, under the same MuJoCo version. The agent files written before keep the old
    path: `evaluate` and `video` take --arm for them."""
    if config.env.arm in asset_names():
        raise ConfigError(f"--arm: the run in {run_dir} was trained on the packaged arm "
                          f"{config.env.arm!r}, which does not move; drop --arm")
    if (run_dir / "agent.pt").is_file():
        raise ConfigError(f"--arm: the run in {run_dir} is finished, so there is nothing to "
                          "resume; `evaluate` and `video` take --arm for its agent files")
    if run_name(run_dir.resolve().name):  # (resolved: `--resume .` in a member's folder)
        raise ConfigError(f"--arm: {run_dir} is named as a comparison's member, whose "
                          "config.yaml must name the file its other members name: put the MJCF "
                          f"file, or a link to it, back at {config.env.arm}")
    ckpt = run_dir / "checkpoint.pt"
    if not ckpt.is_file():
        raise ConfigError(f"--arm: {run_dir} holds no checkpoint.pt (no story finished), so "
                          f"nothing shows that {arm} is the model it was trained on: put the "
                          f"MJCF back at {config.env.arm}, or train anew with --out")
    new = arm_key(arm)
    try:
        now = model_digest(new)
    except (FileNotFoundError, ValueError) as e:
        raise ConfigError(f"--arm: {e}") from None
    state = load_torch(ckpt, "a resume checkpoint")  # (on the CPU: only its digest is read)
    then = state.get("model") if isinstance(state, dict) else None
    if not isinstance(then, dict) or "digest" not in then:
        raise ConfigError(f"--arm: {ckpt} holds no digest of the model it was trained on "
                          "(written before arm-reach kept one), so another arm file cannot "
                          f"be checked against it; put the MJCF back at {config.env.arm}")
    if then.get("mujoco") != now["mujoco"]:
        raise ConfigError(f"--arm: {ckpt} was written under MuJoCo {then.get('mujoco')}, "
                          f"this is {now['mujoco']}, so whether {arm} is its model cannot "
                          f"be checked; resume under MuJoCo {then.get('mujoco')}, or put "
                          f"the MJCF back at {config.env.arm}")
    if then["digest"] != now["digest"]:
        raise ConfigError(f"--arm: {arm} is not the model the run was trained on (its "
                          f"compiled model differs: digest {then['digest']} there, "
                          f"{now['digest']} here); give --arm the MJCF file it was trained "
                          "on")
    return dataclasses.replace(config, env=dataclasses.replace(config.env, arm=new))


def _check_trained_with(run_dir: Path, state: dict, config: Config, model: dict) -> None:
    """Refuse to resume with a config other than the one the run was trained with up to its
    checkpoint: config.yaml edited since. That config is in the checkpoint, or (written before
    checkpoints held it) in the agent file of that story. story.count may change: the stories
    keep their order, and a count below the stories done is refused later; env.arm may name
    another file (`train --resume --arm`) if it compiles to the model the checkpoint names."""
    where = run_dir / "checkpoint.pt"
    data = state
    if not isinstance(state.get("config"), dict):
        where = run_dir / "checkpoints" / f"story_{state['next_story']:04d}.pt"
        if not where.is_file():
            return
        data = load_torch(where, "an arm-reach agent", config.agent.device)
        if not (isinstance(data, dict) and isinstance(data.get("config"), dict)):
            raise ValueError(f"{where}: a damaged arm-reach agent (no config)")
    try:
        trained = run_config(data["config"])
    except ConfigError as e:
        raise ConfigError(f"{where}: the config it holds: {e}") from None
    moved = _same_model(state.get("model"), model)
    changed = {k: v for k, v in differences(trained, config).items()
               if k != "story.count" and not (k == "env.arm" and moved)}
    if changed:
        raise ConfigError(f"{run_dir}/config.yaml differs from the config the run was trained "
                          f"with, which {where} holds ({describe(changed)}; 'there' is the "
                          "run's, 'here' the one given); was config.yaml edited? Put it back "
                          "as it was")


PROGRESS_EVERY_S = 10.0  # how often progress.json is written within a story


class Progress:
    """RUN_DIR/progress.json: where the run stands, within its story too (written at most every
    PROGRESS_EVERY_S seconds, and at each story's end), so that a story of an hour shows how far
    it got, in `compare`'s bar and after a kill. It is a report, never read back by a resume:
    the story in progress is lost at a kill, whatever the file says."""

    def __init__(self, path: Path, stories: int):
        self.path, self.stories, self.last = path, stories, -math.inf
        self.story_steps = self.story_episodes = 0

    def episode(self, r: dict) -> None:
        self.story_steps += r["steps"]
        self.story_episodes += 1
        if time.monotonic() - self.last >= PROGRESS_EVERY_S:
            self.write(r["story"], r["cum_steps"], in_story=True, target_size=r["target_size"])

    def write(self, story: int, cum_steps: int, in_story: bool,
              target_size: float | None = None) -> None:
        self.last = time.monotonic()
        state = {"story": story, "stories": self.stories, "in_progress": in_story,
                 "story_episodes": self.story_episodes, "story_steps": self.story_steps,
                 "cum_steps": cum_steps, "target_size": target_size,
                 "written": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        atomic_write_text(self.path, json.dumps(state) + "\n")
        if not in_story:
            self.story_steps = self.story_episodes = 0


ENGINES = ("batched", "reference")


def train(config: Config, run_dir: Path, resume: bool = False,
          on_episode: Callable[[dict], None] | None = None,
          on_story: Callable[[dict], None] | None = None, engine: str = "batched",
          stop: Callable[[], bool] | None = None) -> Path:
    """Run (or, with `resume`, continue) the stories of `config` into `run_dir`. `engine`
    runs the steps: `batched` (fast, `training.batched`) or `reference` (dm_control's
    `Environment.step`, `training.stories.run_episode`); both compute the same run. If
    `stop()` is true at a story boundary, the run stops there, resumable."""
    if engine not in ENGINES:
        raise ValueError(f"engine: allowed are {list(ENGINES)}, got {engine!r}")
    for name, f in (("on_episode", on_episode), ("on_story", on_story), ("stop", stop)):
        if f is not None and not callable(f):  # said before the run's folder is begun
            raise TypeError(f"{name}: a function or None, got {type(f).__name__} {f!r}")
    config, run_dir = checked_config(config), user_path(run_dir, "run_dir")
    if not resume:
        check_new_name(run_dir, config)  # before the update is built or checked
    if resume and (run_dir / "agent.pt").exists() and _finished(run_dir, config):
        return run_dir  # nothing to build: a C compiler or memory it needs is not asked
    if resume:
        try:
            resolve_arm(config.env.arm)
        except FileNotFoundError as e:  # moved since (a run copied off a cluster)
            raise FileNotFoundError(f"{run_dir / 'config.yaml'}: {e}; the run was trained on "
                                    "that file: put it, or a link to it, back at that path "
                                    "(or, for a run of its own, not a comparison's member, "
                                    "name where it is now: train --resume RUN --arm MJCF)"
                                    ) from None
    torch.set_num_threads(config.torch_threads)
    check_update(config.agent)
    check_memory(config)
    learner = build_learner(config)
    run = run_member(learner, run_dir, resume, on_episode, on_story, stop)
    with unstable_said():
        if engine == "reference":
            return drive(run, learner)
        return drive_batched([run], [learner], learner.agent.agent)[0]


def run_member(learner: Learner, run_dir: Path, resume: bool = False,
               on_episode: Callable[[dict], None] | None = None,
               on_story: Callable[[dict], None] | None = None,
               stop: Callable[[], bool] | None = None) -> Requests:
    """The run as a generator of agent requests (see `training.stories`); returns run_dir.
    If `stop()` is true at a story boundary, it returns there, unfinished and resumable.
    It holds `run_lock(run_dir)` from its first request to its end: one process a run."""
    run_dir = Path(run_dir)
    if not resume:
        _check_new(run_dir, learner.config)
        run_dir.mkdir(parents=True, exist_ok=True)
    with run_lock(run_dir):
        if not resume and any(run_dir.iterdir()):  # another process began it meanwhile
            _check_new(run_dir, learner.config)
        return (yield from _stories(learner, run_dir, resume, on_episode, on_story, stop))


def _finished(run_dir: Path, config: Config) -> bool:
    """Whether the run to resume in `run_dir` has finished (its agent.pt loads); refuses a
    config other than the run's, but for an env.arm that names where the MJCF file was moved
    (`moved_arm`), which `_check_trained_with` checks against the checkpoint's model."""
    movable = (run_dir / "checkpoint.pt").exists() and not (run_dir / "agent.pt").exists()
    changed = {k: v for k, v in differences(load_run_config(run_dir), config).items()
               if k != "env.arm" or not movable}
    if changed:
        raise ConfigError(f"{run_dir}/config.yaml differs from the config given to resume "
                          f"({describe(changed)})")
    if not (run_dir / "agent.pt").exists():
        return False
    # a damaged final agent is not a finished run, nor one of another run (a config.yaml
    # copied in from a run of another arm); nothing is trained, so an MJCF file moved since
    # (config.yaml edited to name where it is) may differ
    agent_config = load_agent(run_dir / "agent.pt")[1]
    moved = agent_config.env.arm.endswith(".xml") and config.env.arm.endswith(".xml")
    check_agent_of_run(run_dir / "agent.pt", agent_config,
                       frozenset({"env.arm"}) if moved else frozenset())
    log.info("%s is finished; nothing to resume", run_dir)
    return True


def _check_new(run_dir: Path, config: Config) -> None:
    """Refuse to start a new run in `run_dir` unless it is a new or empty folder."""
    if run_dir.exists() and not run_dir.is_dir():
        raise RunExistsError(f"{run_dir} exists and is a file; the run directory must be a "
                             "new or empty folder")
    if run_dir.exists() and any(run_dir.iterdir()):
        hint = "it is not a run directory (no config.yaml): give a new or empty folder"
        if (run_dir / "config.yaml").is_file():
            hint = "use --resume to continue it"
            try:  # `train quick`, then `train paper`: both default to the same folder
                changed = differences(load_run_config(run_dir), config)
            except (ConfigError, OSError):  # damaged: --resume says how
                changed = {}
            if changed:
                hint = (f"it holds a run of another config ({describe(changed, 1)}): give a new "
                        "--out for this one (--resume continues that run, with its own config)")
        raise RunExistsError(f"{run_dir} exists and is not empty; {hint}")
    check_new_name(run_dir, config)
    check_sizes(config)


def _stories(learner: Learner, run_dir: Path, resume: bool,
             on_episode: Callable[[dict], None] | None,
             on_story: Callable[[dict], None] | None,
             stop: Callable[[], bool] | None) -> Requests:
    """`run_member`'s body, in the locked folder `run_dir` (made already for a new run)."""
    config = learner.config
    train_targets, test_targets = target_layout(learner.env.physics, config.layout)
    order = story_order(config, len(train_targets))
    sets = {k: v for k, v in (("train", train_targets), ("test", test_targets))
            if getattr(config.evaluation, k)}
    evaluator = Evaluator(config, sets) if config.evaluation.every and sets else None

    episodes, stories, start, wall0, final = [], [], 0, 0.0, {}
    ckpt = run_dir / "checkpoint.pt"
    if resume:
        if _finished(run_dir, config):
            return run_dir
        # (a fresh load, not the learner's model: the controller resizes its target site)
        model = model_digest(config.env.arm)  # kept in each checkpoint, checked here
        if ckpt.exists():
            state = load_torch(ckpt, "a resume checkpoint", config.agent.device)
            story = state.get("next_story") if isinstance(state, dict) else None
            if isinstance(story, bool) or not isinstance(story, int) or story < 0:
                raise ValueError(f"{ckpt}: not a resume checkpoint (no story number); it is "
                                 "written by train at each story's end")
            _check_trained_with(run_dir, state, config, model)
            check_model(ckpt, state.get("model"), model, config.env.arm,
                        f"this run was trained on up to {ckpt}", "resuming would mix two "
                        "physics")
            for key, kind in (("wall_s", (int, float)), ("final_eval", dict)):
                if key in state and (not isinstance(state[key], kind)
                                     or isinstance(state[key], bool)):
                    raise ValueError(f"{ckpt}: not a resume checkpoint ({key} is "
                                     f"{type(state[key]).__name__}); it is written by train at "
                                     "each story's end")
            try:
                start, wall0 = state["next_story"], state["wall_s"]
                _restore(learner, state)
            except (KeyError, TypeError, IndexError, AttributeError) as e:
                raise ValueError(f"{ckpt}: not a resume checkpoint ({type(e).__name__}: {e}); "
                                 "it is written by train at each story's end") from None
            except ValueError as e:  # networks of another shape
                raise ValueError(f"{ckpt}: {e}") from None
            if start > len(order):
                raise ValueError(f"{ckpt}: written after story {start}, but {run_dir}/"
                                 f"config.yaml gives {len(order)} stories; was story.count "
                                 "edited? Put the config back as it was run")
            final = state.get("final_eval", {})
            episodes, stories = _kept(run_dir, state)
            for sub in ("checkpoints", "recordings"):  # written at each story's end
                if (run_dir / sub).exists():
                    check_out(run_dir / sub, f"{run_dir}/{sub}", folder=True)
        else:
            # only a kill between the first story's stories.csv and its checkpoint leaves a
            # story without checkpoint.pt; more means the file was removed
            done = (len(read_csv(run_dir / "stories.csv"))
                    if (run_dir / "stories.csv").exists() else 0)
            if done > 1:
                raise ValueError(f"{ckpt}: missing, but {run_dir}/stories.csv holds {done} "
                                 "stories; resuming would redo them from story 1. Put "
                                 "checkpoint.pt back, or train a new run with --out")
        for p in drop_stale_temporaries(run_dir):  # a write that a kill cut short
            log.info("removed %s, left by a write that was cut short", p)
        if load_run_config(run_dir).env.arm != config.env.arm:  # moved, and checked above
            atomic_write_text(run_dir / "config.yaml", dump_config(config))
            log.info("%s/config.yaml: env.arm is now %s", run_dir, config.env.arm)
        log.info("resuming %s at story %d", run_dir, start)
    else:
        model = model_digest(config.env.arm)
        atomic_write_text(run_dir / "config.yaml", dump_config(config))

    t_run = time.perf_counter() - wall0
    progress = Progress(run_dir / "progress.json", len(order))
    for story in range(start, len(order)):
        if stop is not None and stop():
            log.info("%s stopped after story %d of %d, as asked", run_dir, story, len(order))
            return run_dir
        t0 = time.perf_counter()
        target = train_targets[order[story]]
        number = story + 1  # stories are numbered from 1
        result = yield from run_story(learner, number, target, on_episode=lambda r: (
            episodes.append(r), progress.episode(r), on_episode and on_episode(r)))
        last = story == len(order) - 1
        ev = {}
        if evaluator is not None and ((story + 1) % config.evaluation.every == 0 or last):
            ev = evaluator.run(learner.agent)
            final = ev
        row = {"story": number, "target_index": int(order[story]),
               **{f"target_{k}": round(float(v), 6) for k, v in zip("xyz", target)},
               "episodes": result.episodes, "steps": result.steps,
               "cum_steps": learner.cum_steps, "solved": int(result.solved),
               "reliability": "" if np.isnan(result.reliability) else round(result.reliability, 4),
               **{k: ev.get(k, "") for k in ("train_success", "test_success", "train_steps",
                                              "test_steps")},
               "main_memory": len(learner.main), "local_memory": len(learner.local),
               "wall_s": round(time.perf_counter() - t0, 3)}
        stories.append(row)
        if result.traces:
            save_traces(run_dir / "recordings" / f"story_{number:04d}.npz", result.traces)
        write_csv(run_dir / "episodes.csv", list(EPISODE_COLUMNS), episodes)
        write_csv(run_dir / "stories.csv", list(STORY_COLUMNS), stories)
        save_agent(run_dir / "checkpoints" / f"story_{number:04d}.pt", learner.agent, config,
                   {"story": number, **{k: json_safe(v) for k, v in ev.items()}}, model)
        atomic_torch_save(ckpt, {**_state(learner, story + 1, time.perf_counter() - t_run),
                                 "final_eval": final, "config": to_dict(config),
                                 "model": model})
        progress.write(number, learner.cum_steps, in_story=False)
        if on_story is not None:
            on_story(row)

    metrics = {"stories": len(order), "cum_steps": learner.cum_steps,
               "solved": sum(int(r["solved"]) for r in stories),
               "wall_s": round(time.perf_counter() - t_run, 3),
               **{k: json_safe(v) for k, v in final.items() if not k.endswith("per_target")}}
    atomic_write_text(run_dir / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    save_agent(run_dir / "agent.pt", learner.agent, config, metrics, model)
    return run_dir
