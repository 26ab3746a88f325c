"""Evaluate a trained agent: a run directory, an agent file, or a shipped agent's name."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

from arm_reach.agents import load_agent
from arm_reach.env import load_physics, target_layout
from arm_reach.io import atomic_write_text
from arm_reach.resources import data_dir
from arm_reach.training.evaluation import Evaluator


def resolve_agent(source: str | Path) -> Path:
    """RUN_DIR -> RUN_DIR/agent.pt; a file as it is; a name -> the shipped agents/NAME.pt."""
    path = Path(source)
    if path.is_dir():
        path = path / "agent.pt"
        if not path.is_file():
            raise FileNotFoundError(f"{source}: no agent.pt (is the run finished?)")
        return path
    if path.is_file():
        return path
    try:
        shipped = data_dir("agents") / f"{path.stem}.pt"
        names = sorted(p.stem for p in data_dir("agents").glob("*.pt"))
    except FileNotFoundError:
        shipped, names = None, []
    if shipped is not None and shipped.is_file() and len(path.parts) == 1:
        return shipped
    raise FileNotFoundError(f"{source}: no such run directory or agent file; "
                            f"shipped agents are {names}")


def _table(result: dict) -> str:
    lines = ["set    targets  success  mean steps to reach", "-----  -------  -------  " + "-" * 19]
    for name in ("train", "test"):
        if f"{name}_success" in result:
            n = len(result[f"{name}_per_target"])
            steps = result[f"{name}_steps"]
            lines.append(f"{name:<5}  {n:>7}  {result[f'{name}_success']:>7.3f}  "
                         f"{'-' if math.isnan(steps) else f'{steps:.1f}':>19}")
    return "\n".join(lines)


def evaluate_agent(source: str | Path, out: str | Path | None = None,
                   on_done: Callable[[int, int], None] | None = None) -> dict:
    """Noise-free evaluation at S_min on all training and test targets; writes JSON.
    `on_done(finished, total)` reports the episodes finished."""
    path = resolve_agent(source)
    agent, config = load_agent(path)
    train, test = target_layout(load_physics(config.env.arm), config.layout)
    result = Evaluator(config, {"train": train, "test": test}).run(agent, on_done)
    if out is None:  # beside the agent, unless it is a shipped one: then the current folder
        name = f"{path.stem}_evaluation.json"
        try:
            shipped = data_dir("agents").resolve() == path.resolve().parent
        except FileNotFoundError:
            shipped = False
        out = Path(name) if shipped else path.with_name(name)
    out = Path(out)
    clean = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in result.items()}
    atomic_write_text(out, json.dumps({"agent": str(path), **clean}, indent=2) + "\n")
    return {**result, "table": _table(result), "path": out}
