"""Evaluate a trained agent: a run directory, an agent file, or a shipped agent's name."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from arm_reach.agents import DDPG
from arm_reach.agents.ddpg import read_agent
from arm_reach.config import Config, ConfigError
from arm_reach.env import (
    check_model,
    check_target_size,
    load_physics,
    model_digest,
    target_layout,
)
from arm_reach.env.physics import ArmPhysics
from arm_reach.errors import unstable_said
from arm_reach.io import atomic_write_text, check_out, json_safe, read_json
from arm_reach.resources import arm_key, data_dir, resolve_agent
from arm_reach.training.evaluation import Evaluator


def _table(result: dict) -> str:
    lines = ["set    targets  success  mean steps to reach", "-----  -------  -------  " + "-" * 19]
    for name in ("train", "test"):
        if f"{name}_success" in result:
            n = len(result[f"{name}_per_target"])
            steps = result[f"{name}_steps"]
            lines.append(f"{name:<5}  {n:>7}  {result[f'{name}_success']:>7.3f}  "
                         f"{'-' if math.isnan(steps) else f'{steps:.1f}':>19}")
    return "\n".join(lines)


def default_out(agent_path: Path) -> Path:
    """Where an evaluation is written by default: beside the agent, unless it is a shipped
    one; then in the current folder."""
    name = f"{agent_path.stem}_evaluation.json"
    try:
        shipped = data_dir("agents").resolve() == agent_path.resolve().parent
    except FileNotFoundError:
        shipped = False
    return Path(name) if shipped else agent_path.with_name(name)


def open_agent(path: Path, arm: str | None = None) -> tuple[DDPG, Config, ArmPhysics]:
    """An agent file and the physics of its config's arm, or of `arm` (the same MJCF moved
    elsewhere: the model digest the file holds must match): an arm that cannot be loaded (a
    model file moved since the run), or another model than the one it was trained on, is an
    error of the agent file."""
    from arm_reach.training.rundir import check_agent_of_run
    agent, config, model = read_agent(path)
    check_agent_of_run(path, config, frozenset() if arm is None else frozenset({"env.arm"}))
    trained_at = config.env.arm
    if arm is not None:
        if model is None:  # (`read_agent` refuses a model entry that is not two strings)
            raise ValueError(f"--arm: {path} holds no digest of the model it was trained on "
                             "(written before arm-reach kept one), so another arm file cannot "
                             f"be checked against it; put the MJCF back at {config.env.arm}")
        config = dataclasses.replace(config, env=dataclasses.replace(config.env,
                                                                     arm=arm_key(arm)))
    try:
        physics = load_physics(config.env.arm)
    except (FileNotFoundError, ValueError) as e:
        if arm is not None:
            raise ConfigError(f"--arm: {e}") from None
        moved = ("; if the MJCF file was moved, --arm PATH names where it is now"
                 if isinstance(e, FileNotFoundError) else "")
        raise ConfigError(f"{path}: the agent's config: {e}{moved}") from None
    now = model_digest(config.env.arm, physics)
    if arm is not None and model["mujoco"] != now["mujoco"]:
        raise ConfigError(f"--arm: {path} was written under MuJoCo {model['mujoco']}, this "
                          f"is {now['mujoco']}, so whether {arm} is its model cannot be checked; "
                          f"drop --arm (with the MJCF file at {trained_at}, the "
                          f"agent runs with a warning), or use MuJoCo {model['mujoco']}")
    if arm is not None and model["digest"] != now["digest"]:
        raise ConfigError(f"--arm: {arm} is not the model {path} was trained on: its compiled "
                          f"model differs (digest {model['digest']} there, {now['digest']} "
                          "here); give --arm the MJCF file it was trained on")
    check_model(path, model, now, config.env.arm, f"{path} was trained on",
                "it would run on another physics")
    try:  # what only the arm can check: its layout, and S_min on its targets
        train, test = target_layout(physics, config.layout)
        check_target_size(physics, np.concatenate([train, test]), config.curriculum.s_min,
                          "curriculum.s_min")
    except (FileNotFoundError, ValueError) as e:
        raise ConfigError(f"{path}: the agent's config: {e}") from None
    return agent, config, physics


def check_fits(path: Path, agent: DDPG, env, arm: str) -> None:
    """Refuse an agent whose networks do not fit the environment it is to drive (a file of
    one arm with the config of another)."""
    want = env.dims
    if (agent.obs_dim, agent.action_dim) != want:
        raise ValueError(f"{path}: its networks take {agent.obs_dim} observations and give "
                         f"{agent.action_dim} actions, but its config's arm {arm!r} has "
                         f"{want[0]} and {want[1]}; the file is damaged or of another arm")


def check_replaceable(out: Path) -> None:
    """An evaluation replaces only an earlier one (a JSON that names its agent and holds success
    per target), never another file of the user's: an export's JSON beside its agent, a config
    written as JSON, a figure."""
    if not out.exists():
        return
    try:
        data = read_json(out)
    except (ValueError, OSError):
        data = {}
    earlier = isinstance(data.get("agent"), str) and any(k.endswith("_per_target") for k in data)
    if not earlier:
        raise ValueError(f"--out: {out} exists and is not an earlier evaluation (the JSON of "
                         "one names its agent): give another --out, or move that file")


def evaluate_agent(source: str | Path, out: str | Path | None = None,
                   on_done: Callable[[int, int], None] | None = None,
                   arm: str | None = None) -> dict:
    """Noise-free evaluation at S_min on all training and test targets; writes JSON.
    `on_done(finished, total)` reports the episodes finished; `arm`, as `open_agent`'s."""
    path = resolve_agent(source)
    out = check_out(default_out(path) if out is None else out, "--out", reads=(path,))
    check_replaceable(out)
    agent, config, physics = open_agent(path, arm)
    train, test = target_layout(physics, config.layout)
    evaluator = Evaluator(config, {"train": train, "test": test})
    check_fits(path, agent, evaluator.envs[0], config.env.arm)
    with unstable_said():  # an arm's model edited since the run: one error, as train's
        result = evaluator.run(agent, on_done)
    clean = {k: json_safe(v) for k, v in result.items()}
    atomic_write_text(out, json.dumps({"agent": str(path), **clean}, indent=2) + "\n")
    return {**result, "table": _table(result), "path": out}
