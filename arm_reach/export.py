"""Ship a comparison's representative agent: the member of one condition with the median final
test success (`report.median_run`), or a member named, written as AGENT.pt with AGENT.yaml (its
config) and AGENT.json (its final metrics, and where and how it was chosen) beside it."""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

from arm_reach.io import atomic_write_files, check_out, json_safe, read_json, user_path
from arm_reach.report import load_comparison, median_run
from arm_reach.training.rundir import run_name


def choose(comparison: Path, condition: str, member: str | None = None) -> tuple[dict, list]:
    """(the run to ship, every finished run of the condition); the median run needs every run
    of the condition finished, so that all are taken at the same final story."""
    runs = load_comparison(comparison)
    if condition not in runs:
        raise ValueError(f"--condition: allowed are {sorted(runs)} (the conditions in "
                         f"{comparison}), got {condition!r}")
    pool = sorted(runs[condition], key=lambda r: r["seed"])
    if member is not None:
        names = [r["dir"].name for r in pool]
        if member not in names:
            raise ValueError(f"--member: allowed are {names}, got {member!r}")
        run = pool[names.index(member)]
        if not run["done"]:
            raise ValueError(f"--member {member}: not finished ({len(run['stories'])} stories, "
                             "no agent.pt); only a finished run has a final agent to ship")
        return run, [r for r in pool if r["done"]]
    unfinished = [f"{r['dir'].name} ({len(r['stories'])} stories)" for r in pool if not r["done"]]
    listed = {r["dir"].name for r in pool}  # a run inside its first story has no rows yet
    unfinished += [f"{d.name} (0 stories)" for d in sorted(Path(comparison).iterdir())
                   if run_name(d.name) and d.name.startswith(f"{condition}_seed")
                   and (d / "config.yaml").is_file()  # (a folder only named as a member
                   and d.name not in listed and not (d / "agent.pt").is_file()]  # is none)
    if unfinished:
        raise ValueError(f"{comparison}: {', '.join(unfinished)} not finished; the median of "
                         f"the final test success needs every {condition} run finished (or "
                         "give --member NAME)")
    lengths = {len(r["stories"]) for r in pool}
    if len(lengths) > 1:
        raise ValueError(f"{comparison}: the {condition} runs finished different numbers of "
                         f"stories ({sorted(lengths)}); give --member NAME")
    run = median_run(pool, lengths.pop())
    if run is None:
        raise ValueError(f"{comparison}: no {condition} run has a test success at its last "
                         "story (evaluation.test was off, or evaluation.every was 0); give "
                         "--member NAME")
    return run, pool


def check_replaceable(out: Path) -> None:
    """OUT.pt, OUT.yaml and OUT.json replace only an earlier export (its OUT.json names the
    comparison and member it came from, or OUT.pt is an agent), never a file of the user's,
    such as a config."""
    three = [out, out.with_suffix(".yaml"), out.with_suffix(".json")]
    there = [p for p in three if p.exists()]
    if not there:
        return
    try:
        info = read_json(three[2])
    except (ValueError, FileNotFoundError):
        info = {}
    if {"comparison", "member"} <= set(info):
        return
    # else only a shipped agent written before exports named their source, with its own
    # config and its metrics beside it
    config = _agent_config(out)
    yaml, notes = three[1], three[2]
    mine = None
    if config is None:
        mine = there[0]
    elif yaml.exists() and not _is_config_of(yaml, config):
        mine = yaml
    elif notes.exists() and not {"stories", "cum_steps"} <= set(info):
        mine = notes
    if mine is not None:
        raise ValueError(f"--out: {mine} exists and is not part of an exported agent (an "
                         f"export writes {', '.join(p.name for p in three)}, and replaces only "
                         "an earlier export); give another --out")


def _agent_config(path: Path):
    """The config inside an arm-reach agent file, or None if `path` is none."""
    from arm_reach.agents import load_agent
    try:
        return load_agent(path)[1]
    except (ValueError, OSError, EOFError):
        return None


def _is_config_of(path: Path, config) -> bool:
    """Whether a YAML file is the config `config` (as an export writes beside its agent), but
    for how the run was computed and a story count a resume extended."""
    from arm_reach.config import differences, read_yaml_file
    from arm_reach.training.rundir import HOW_RUN, run_config
    try:
        data = read_yaml_file(path)
        if not isinstance(data, dict):  # (text, a list: not a config)
            return False
        changed = differences(run_config(data), config)
    except (ValueError, TypeError, OSError):
        return False
    return not set(changed) - HOW_RUN - {"story.count"}


def export(comparison: Path, condition: str, out: Path, member: str | None = None) -> dict:
    """Write OUT (.pt), OUT.yaml and OUT.json for the chosen run; returns the JSON's content."""
    from arm_reach.agents import load_agent
    from arm_reach.training.rundir import check_agent_of_run
    out = check_out(out, "--out", suffix=".pt")
    for beside in (out.with_suffix(".yaml"), out.with_suffix(".json")):
        check_out(beside, "--out")  # all three are checked before any is written
    check_replaceable(out)
    run, pool = choose(user_path(comparison, "comparison"), condition, member)
    agent_file = run["dir"] / "agent.pt"
    # a damaged agent file, or one of another run, fails here, before anything is written
    _, agent_config = load_agent(agent_file)
    check_agent_of_run(agent_file, agent_config)
    metrics_file = run["dir"] / "metrics.json"
    metrics = read_json(metrics_file) if metrics_file.exists() else {}  # (a folder: refused)
    final = {r["dir"].name: json_safe(float(r["stories"][-1]["test_success"] or "nan"))
             for r in pool}  # null for a run without test evaluation
    info = {  # the run's metrics first: the export's own record of where it came from wins
        **metrics,
        "comparison": str(Path(comparison).absolute()),
        "member": run["dir"].name,
        "chosen": ("named with --member" if member is not None else
                   f"the median final test success of the {len(pool)} {condition} runs "
                   "(the lower middle one for an even count)"),
        "final_test_success": final,
        "exported": time.strftime("%Y-%m-%d", time.gmtime()),
        "machine": f"{platform.machine()}, {platform.system()}",
    }
    text = json.dumps(info, indent=2, allow_nan=False) + "\n"
    atomic_write_files({out: agent_file.read_bytes(),  # replaced last: what is looked up
                        out.with_suffix(".yaml"): (run["dir"] / "config.yaml").read_bytes(),
                        out.with_suffix(".json"): text.encode()})
    return info
