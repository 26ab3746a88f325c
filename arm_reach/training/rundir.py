"""Reading a run directory: its config, what it is if it is not one, and whether an agent
file in it is its own. Light: only the config and the file helpers (the report reads runs
without torch or MuJoCo)."""

from __future__ import annotations

import os
import re
import typing
from pathlib import Path

from arm_reach.config import (
    Config,
    ConfigError,
    CurriculumConfig,
    describe,
    differences,
    from_dict,
    read_yaml_file,
)
from arm_reach.io import RUN_FILES, runs_in

CONDITIONS = tuple(sorted(typing.get_args(typing.get_type_hints(CurriculumConfig)["condition"])))
# a comparison's members: CONDITION_seedN, for compare's two conditions (not any *_seedN: a
# folder of train's outputs, such as jaco_baseline_seed0, is not a comparison)
MEMBER_NAME = re.compile(rf"^(?P<condition>{'|'.join(CONDITIONS)})_seed(?P<seed>\d+)$")


def run_name(name: str) -> bool:
    """Whether a folder name is a comparison member's (CONDITION_seedN)."""
    return MEMBER_NAME.match(name) is not None


def check_name(d: Path, config: Config) -> None:
    """Refuse a member folder whose name (CONDITION_seedN, all that the report and compare
    read it by) says another condition or seed than its config: a folder copied or renamed
    by hand would count as another member."""
    c, seed = config.curriculum.condition, config.seed
    if run_name(d.name) and d.name != f"{c}_seed{seed}":  # (baseline_seed07 is not 7's)
        raise ConfigError(f"{d}: its config.yaml is of condition {c!r} and seed {seed}, not "
                          f"what the folder's name says; rename it {c}_seed{seed}, or move it "
                          "out (a copy of another member?)")


def check_new_name(run_dir: Path, config: Config) -> None:
    """Refuse a new run whose folder is named as a comparison's member (CONDITION_seedN) of
    another condition or seed than its config: report, compare and export would refuse it
    after the training (`check_name`), so it is said before."""
    c, seed = config.curriculum.condition, config.seed
    # the name as given (`.` too) and where a link leads: the report reads a member by its
    # name in the comparison, which may be either
    names = (Path(os.path.abspath(run_dir)).name, Path(run_dir).resolve().name)
    for m in filter(None, map(MEMBER_NAME.match, dict.fromkeys(names))):
        if (m["condition"], m["seed"]) == (c, str(seed)):
            continue
        want = [f"--set curriculum.condition={m['condition']}"] * (m["condition"] != c) + [
            f"--seed {int(m['seed'])}"] * (m["seed"] != str(seed))
        fix = (f"give {' and '.join(want)}, or another --out" if str(int(m["seed"])) == m["seed"]
               else "another --out (a member's seed is written without leading zeros)")
        shown = str(run_dir) if Path(str(run_dir)).name == m.string else f"{run_dir} ({m.string})"
        raise ConfigError(f"--out: {shown} is named as a comparison's member of condition "
                          f"{m['condition']!r} and seed {m['seed']}, but the config is of "
                          f"condition {c!r} and seed {seed}; {fix}")


def run_config(data: dict) -> Config:
    """A run's config as written by any version of train (config.yaml, or the copy inside its
    agent files)."""
    agent = data.get("agent")
    if isinstance(agent, dict) and "update" not in agent:
        # written before agent.update existed, when every update ran in torch: it still does
        data = {**data, "agent": {**agent, "update": "torch"}}
    return from_dict(data)


def _not_a_run(d: Path) -> str:
    """Why `d` is not a run directory, for the error that says so."""
    if not d.exists():
        return "no such folder; give a run directory (the --out of `arm-reach train`)"
    if not d.is_dir():
        return ("a file, not a run directory; give the folder that holds it"
                if d.name in RUN_FILES else "a file, not a run directory")
    members = runs_in(d)
    if members:
        return (f"a folder of runs (a comparison's?), not a run directory (no config.yaml); "
                f"give one of its runs, e.g. {members[0]}")
    return "not a run directory (no config.yaml)"


# keys that say how a run was computed, not what it learned (an agent written before
# agent.update existed holds none)
HOW_RUN = {"agent.update", "agent.compile", "agent.device", "torch_threads"}


def check_agent_of_run(agent_file: Path, agent_config: Config,
                       ignore: frozenset[str] = frozenset()) -> None:
    """An agent file in a run directory (RUN/agent.pt, RUN/checkpoints/story_K.pt) holds the
    config of that run, or it is one error: an agent copied in from another run, or another
    arm, is not that run's. Keys in `ignore` may differ (env.arm, where `--arm` names the
    moved MJCF file and its model digest is checked instead)."""
    agent_file = Path(agent_file)
    run_dir = agent_file.parent.parent if agent_file.parent.name == "checkpoints" else (
        agent_file.parent if agent_file.name == "agent.pt" else None)
    if run_dir is None or not (run_dir / "config.yaml").is_file() or not any(
            (run_dir / f).is_file() for f in ("stories.csv", "checkpoint.pt")):
        return  # not a run's folder: an agent kept beside a config of the user's
    changed = {k: v for k, v in differences(agent_config, load_run_config(run_dir)).items()
               if k not in HOW_RUN | {"story.count"} | ignore}  # (a count a resume may extend)
    then, now = changed.get("env.arm", ("", ""))
    if set(changed) == {"env.arm"} and str(then).endswith(".xml") and str(now).endswith(".xml"):
        # written before `train --resume --arm` moved the run's MJCF file
        raise ValueError(f"{agent_file}: written while the run's MJCF file was at {then}; its "
                         f"config.yaml names {now} now: give --arm {now}")
    if changed:
        raise ValueError(f"{agent_file}: not the agent of the run in {run_dir}: its config "
                         f"differs from the run's config.yaml ({describe(changed)}; 'there' is "
                         "the agent file)")


def load_run_config(run_dir: Path) -> Config:
    path = Path(run_dir) / "config.yaml"
    if path.is_dir():
        raise ValueError(f"{path}: a folder, where the run's config file belongs; the run "
                         "folder is damaged")
    if not path.is_file():
        raise FileNotFoundError(f"{run_dir}: {_not_a_run(Path(run_dir))}")
    data = read_yaml_file(path, "; the run's config is damaged")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping; the run's config is damaged")
    try:
        return run_config(data)
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None
