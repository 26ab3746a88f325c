"""A comparison: every (condition, seed) member is an ordinary `train` run in OUT/NAME.

Members run in parallel on local processes (default) or as tasks on an existing Ray cluster.
Rerunning the same comparison skips finished members and resumes killed ones.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import multiprocessing as mp
import operator
import os
import time
import zipfile
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from arm_reach.config import (
    Config,
    ConfigError,
    checked_config,
    load_config,
    override_list,
    parse_override,
    sets_key,
)
from arm_reach.errors import TrainingDiverged, WorkerLost
from arm_reach.io import check_int, drop_unbegun, is_run_dir, user_path
from arm_reach.training.rundir import CONDITIONS, check_name, run_name

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Member:
    name: str
    config: Config

    def status(self, out: Path) -> str:
        d = out / self.name
        if (d / "agent.pt").is_file():
            return "done"
        return "resume" if (d / "config.yaml").is_file() else "new"


MAX_SEEDS = 10_000  # a sweep's runs per condition; more is a typo, not a plan
MAX_WORKERS = 1024  # processes on one machine; more is a typo (and overflows a semaphore)


def check_workers(workers: int) -> None:
    try:  # (an int or a numpy integer, not a bool)
        count = None if isinstance(workers, bool) else operator.index(workers)
    except TypeError:
        count = None
    if count is None or not 1 <= count <= MAX_WORKERS:
        raise ValueError(f"--workers: must be 1..{MAX_WORKERS} (processes on this machine, "
                         f"one a core), got {workers!r}")


def members(config_source: str | Path, seeds: int, conditions: list[str],
            overrides: list[str] = (), first_seed: int = 0) -> list[Member]:
    """One member per condition and seed first_seed..first_seed+seeds-1; configs are checked
    before any work."""
    overrides = override_list(overrides)
    check_int(seeds, "seeds")
    check_int(first_seed, "first_seed")
    if isinstance(conditions, str):
        raise TypeError(f"conditions: a list of conditions, got the string {conditions!r}")
    bad = [c for c in conditions if c not in CONDITIONS]
    if bad or not conditions or len(set(conditions)) < len(conditions):
        raise ValueError(f"--conditions: allowed are {list(CONDITIONS)}, each at most once, "
                         f"got {conditions}")
    if not 1 <= seeds <= MAX_SEEDS:
        raise ValueError(f"--seeds: must be 1..{MAX_SEEDS:,} (runs per condition), got {seeds}")
    from arm_reach.config import INT64_MAX
    if not 0 <= first_seed <= INT64_MAX - seeds + 1:  # the last seed is a 64-bit integer too
        raise ValueError(f"--first-seed: must be 0..{INT64_MAX - seeds + 1:,} with --seeds "
                         f"{seeds}, got {first_seed}")
    for text in overrides:  # compare sets these per member: an override would be lost
        override = parse_override(text)
        for key, flag in (("seed", "--first-seed and --seeds"),
                          ("curriculum.condition", "--conditions")):
            if sets_key(override, key):
                given = text.partition("=")[0].strip()
                what = key if given == key else f"{given} (it sets {key})"
                raise ValueError(f"--set {what}: compare sets {key} for each member; use "
                                 f"{flag}")
    return [Member(f"{c}_seed{s}", load_config(config_source, [*overrides,
                                                               f"curriculum.condition={c}",
                                                               f"seed={s}"]))
            for c in conditions for s in range(first_seed, first_seed + seeds)]


def check_not_in_a_run(out: Path) -> None:
    """Refuse a comparison folder that is, or lies directly in, a run directory (config.yaml
    and a run's own files): its members and report would be written among that run's files."""
    parent = out.resolve().parent
    for folder, where in ((out, "is a run directory"),
                          (parent, f"lies in the run directory {parent}")):
        if is_run_dir(folder):
            raise ValueError(f"--out: {out} {where} (it holds config.yaml and the run's files); "
                             "a comparison's folder holds one folder per member: give another "
                             "--out")


def check_existing(todo: list[Member], out: Path) -> None:
    """Refuse, before any work, a run folder already in `out` that was run with another config
    (but for its seed and condition): rerunning skips a finished member and resumes a killed
    one, and the report compares every run in the folder, so a changed command would
    otherwise report the old runs as the new, or set runs of two configs side by side."""
    from arm_reach.config import as_overrides, describe, member_differences
    from arm_reach.report import check_run
    from arm_reach.training.rundir import load_run_config
    if not todo or not out.is_dir():
        return
    for m in todo:  # what each member's run would find only once the members before it ran
        d = out / m.name
        if d.exists() and not d.is_dir():
            raise ValueError(f"--out: {d} exists and is a file, where the run folder of "
                             f"{m.name} belongs; move it, or give a new --out")
        if d.is_dir() and not (d / "config.yaml").is_file() and any(d.iterdir()):
            raise ValueError(f"--out: {d} is not a run folder (no config.yaml) and not empty; "
                             "move it, or give a new --out")
        for name in ("checkpoint.pt", "agent.pt"):
            if (d / name).exists() and not zipfile.is_zipfile(d / name):
                raise ValueError(f"{d / name}: not a torch file (damaged, empty or a folder); "
                                 f"move {d} out of {out}, or give a new --out")
    names = {m.name for m in todo}
    for d in sorted(out.iterdir()):
        if run_name(d.name) and (d / "config.yaml").is_file():
            config = load_run_config(d)
            check_name(d, config)
            if d.name in names and (d / "agent.pt").is_file():  # skipped, then reported
                check_run(d, config)  # its logs must be whole
            changed = member_differences(config, todo[0].config)
            if changed:
                hint = (f", or add what it was run with: "
                        f"{as_overrides({k: a for k, (a, _) in changed.items()})}"
                        if len(changed) <= 3 else "")
                raise ConfigError(f"--out: {d} was run with another config "
                                  f"({describe(changed, 1)}); give a new --out{hint}")


STOP = "STOP"  # a file of this name in a comparison folder stops its runs at a story's end
LOCK = ".compare.lock"  # held by the compare running on the folder


def stop_asked(out: Path) -> Callable[[], bool]:
    """Whether OUT/STOP exists: every run then stops at its next story boundary, resumable."""
    return lambda: (out / STOP).exists()


def run_member(member: Member, out: Path) -> str:
    """Train (or resume) one member into out/NAME; a finished member is left as it is."""
    from arm_reach.training.run import train
    status = member.status(out)
    stop = stop_asked(out)
    if status != "done" and not stop():  # a member still waiting when a stop came: not begun
        try:
            train(member.config, out / member.name, resume=status == "resume", stop=stop)
        except TrainingDiverged as e:  # said with the member's name: it reaches compare's user
            raise type(e)(f"{member.name}: {e}") from None  # (run_local drops its folder)
    return member.name


def stories_done(out: Path, names: list[str]) -> int:
    total = 0
    for n in names:
        path = out / n / "stories.csv"
        if path.is_file():
            # lines counted as bytes: a damaged file is refused where it is read, not here
            total += max(0, len(path.read_bytes().splitlines()) - 1)
    return total


def new_stories(out: Path, shown: dict[str, tuple[int, int]]) -> list[tuple[str, dict]]:
    """The rows of the members' `stories.csv` past those already reported, as (name, row):
    `shown[name]` is (the file's rows when last read, the last story number reported), and is
    moved on. By story number, so that a row dropped at a resume (a story written before its
    checkpoint) and written again is reported again. For the progress lines only: a file that
    cannot be read now is tried again at the next call."""
    from arm_reach.io import read_csv
    rows = []
    for name, (count, last) in shown.items():
        now = stories_done(out, [name])
        if now == count:
            continue
        try:
            found = read_csv(out / name / "stories.csv")
            numbers = [int(r["story"]) for r in found]
        except (OSError, ValueError, KeyError):
            continue
        rows += [(name, r) for r, k in zip(found, numbers) if k > last]
        shown[name] = (now, max(numbers, default=0))
    return rows


def steps_done(out: Path, names: list[str]) -> int:
    """Learning steps the members have run, stories in progress included (their
    progress.json): for the progress bar only, so a file being replaced or unreadable counts
    as none."""
    import json
    total = 0
    for n in names:
        try:
            total += int(json.loads((out / n / "progress.json").read_text())["cum_steps"])
        except (OSError, ValueError, KeyError, TypeError):
            pass
    return total


def run_order(todo: list[Member], out: Path) -> list[Member]:
    """The order members start in, one a worker: those begun first (their finished stories
    wait on them), then seed by seed, so that the conditions of a seed run side by side and a
    comparison stopped early holds matched pairs."""
    return sorted(todo, key=lambda m: (m.status(out) != "resume", m.config.seed))


def deal(todo: list[Member], out: Path, groups: int) -> list[list[Member]]:
    """The members dealt into at most `groups` lockstep groups with about the same number of
    stories left in each (the longest first, each to the group with the fewest so far), so
    that on a resume no group runs on alone for hours while another core idles. With every
    member at the start, this deals them in turn."""
    left = [m.config.stories - stories_done(out, [m.name]) for m in todo]
    dealt: list[list[Member]] = [[] for _ in range(min(groups, len(todo)))]
    load = [0] * len(dealt)
    for i in sorted(range(len(todo)), key=lambda i: -left[i]):
        # the group with the fewest stories left, then the fewest members (a member with
        # none left, killed before its agent.pt, still needs a group of its own to finish)
        g = min(range(len(dealt)), key=lambda k: (load[k], len(dealt[k])))
        dealt[g].append(todo[i])
        load[g] += max(left[i], 0)
    return [sorted(g, key=todo.index) for g in dealt if g]


def run_group(group: list[Member], out: Path,
              on_finish: Callable[[int], None] | None = None,
              on_story: Callable[[int, dict], None] | None = None) -> list[str]:
    """Train (or resume) these members (none finished) in lockstep in this process, with one
    batched agent; `on_finish(i)` when member i is done, `on_story(i, row)` per story."""
    from arm_reach.training.lockstep import run_lockstep
    run_lockstep([(m.config, out / m.name, m.status(out) == "resume") for m in group],
                 on_finish, on_story, stop=stop_asked(out))
    return [m.name for m in group]


def run_local(todo: list[Member], out: Path, workers: int,
              on_progress: Callable[[int, int], None] | None = None,
              lockstep: bool = False) -> None:
    """Each member in its own process or, with `lockstep`, the members dealt into `workers`
    groups, each group in lockstep in its own process (processes are spawned, so torch threads
    never cross a fork)."""
    if lockstep:
        tasks = [(run_group, g) for g in deal(todo, out, workers)]
    else:
        tasks = [(run_member, m) for m in run_order(todo, out)]
    made = [out / m.name for m in todo if not (out / m.name).exists()]
    ctx = mp.get_context("spawn")
    absl = logging.getLogger("absl").level  # the workers log MuJoCo's warnings as we would
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_log_level,
                             initargs=("absl", absl)) as pool:
        try:
            pending = {pool.submit(fn, arg, out) for fn, arg in tasks}
            while pending:
                finished, pending = wait(pending, timeout=2.0, return_when=FIRST_COMPLETED)
                for f in finished:
                    e = f.exception()
                    if isinstance(e, BrokenExecutor):  # a worker killed, or crashed
                        left = [m.name for m in todo if m.status(out) != "done"]
                        raise WorkerLost(
                            "a worker process died without an error of its own (killed: the "
                            "kernel's out-of-memory killer, a kill -9; or crashed); unfinished: "
                            f"{', '.join(left)}; finished stories are kept, and the same "
                            "command resumes the rest") from None
                    if e is not None:  # stop the others now, not hours later
                        raise e
                if on_progress is not None:
                    done = sum(m.status(out) == "done" for m in todo)
                    on_progress(done, min(workers, len(todo) - done))
        except BaseException:
            # a running worker would otherwise go on to its end (hours), and the command with
            # it, after a failed member or a SIGTERM to this process alone (a Ctrl-C reaches
            # the workers too); each loses only its story in progress, as at a Ctrl-C
            workers_now = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            _stop(workers_now)
            for d in made:  # members stopped inside their first story: nothing to resume
                drop_unbegun(d)
            raise


def _log_level(name: str, level: int) -> None:
    logging.getLogger(name).setLevel(level)


def _stop(processes) -> None:
    """Terminate worker processes, and kill any that has not gone after a few seconds."""
    processes = list(processes)
    for proc in processes:
        proc.terminate()
    for proc in processes:
        proc.join(timeout=5)
        if proc.is_alive():
            proc.kill()
            proc.join(timeout=5)


def _fit_one_at_a_time(left: list[Member], replay: bool) -> bool:
    from arm_reach.config import MachineLacks
    from arm_reach.training.run import check_memory
    try:
        for m in left:
            check_memory(m.config, 1, replay=replay)
    except MachineLacks:
        return False
    return True


def _check_machine(left: list[Member], out: Path, workers: int, backend: str,
                   lockstep: bool) -> None:
    """Refuse, before anything is written, what the runs `left` cannot do here: a C build that
    cannot be made, a CUDA device or memory this machine lacks, an arm that cannot be loaded,
    a target too large."""
    from arm_reach.agents.ddpg import check_update
    from arm_reach.config import MachineLacks
    from arm_reach.errors import NativeBuildError
    from arm_reach.training.run import check_memory, check_sizes
    replay, alone_fits = backend != "ray", False
    try:
        if backend == "local":
            check_update(left[0].config.agent)
        # the runs this machine holds at once (Ray's replay memories are its nodes' to hold)
        at_once = 1 if backend == "ray" else len(left) if lockstep else min(workers, len(left))
        for m in left:
            try:
                check_memory(m.config, at_once, replay=replay)
            except MachineLacks:  # (if not even one at a time fits, what was asked is the error)
                alone_fits = at_once > 1 and _fit_one_at_a_time(left, replay)
                raise
            check_sizes(m.config)
    except (NativeBuildError, MachineLacks) as e:
        if alone_fits:
            raise type(e)(f"{e}; one run at a time fits: --workers 1, without --lockstep "
                          "(the runs' configs unchanged, so begun runs resume)") from None
        begun = [m.name for m in left if m.status(out) == "resume"]
        if not begun:
            raise
        raise type(e)(f"{e}; but the runs begun in {out} ({len(begun)}, such as {begun[0]}) "
                      "resume only with the config they began with: run this command on a "
                      "machine that has what it asks for, or give a new --out") from None


def compare(todo: list[Member], out: Path, workers: int = 2, backend: str = "local",
            address: str | None = None,
            on_progress: Callable[[int, int], None] | None = None,
            lockstep: bool = False) -> float:
    """Run every member that is not finished; returns the wall seconds it took. With
    `lockstep`, the members train in `workers` lockstep groups (one batched agent each); with
    one worker, in this process."""
    out = user_path(out, "out")
    if not todo:
        raise ValueError("todo: no members to run; give members(...) of one condition or more")
    if lockstep and backend != "local":
        raise ValueError("--lockstep runs on this machine: use it with --backend local")
    if backend not in ("local", "ray"):
        raise ValueError(f"--backend: allowed are 'local', 'ray', got {backend!r}")
    if backend == "local" and address is not None:
        raise ValueError("--address: only with --backend ray (a local comparison runs on this "
                         "machine)")
    check_workers(workers)
    if backend == "ray":
        from arm_reach.distributed import check_ray, cluster_address
        check_ray()  # before anything is written
        cluster_address(address)  # (run_ray resolves it again, naming where it came from)
    from arm_reach.report import check_results_md
    check_not_in_a_run(out)
    check_results_md(out)  # the report at the end would replace it
    todo = [dataclasses.replace(m, config=checked_config(m.config)) for m in todo]
    check_existing(todo, out)
    left = [m for m in todo if m.status(out) != "done"]
    if left:
        _check_machine(left, out, workers, backend, lockstep)
        layers = len(todo[0].config.agent.hidden)  # a lockstep group shares agent.*
        if lockstep and layers > 1:
            log.warning("--lockstep with %d hidden layers: groups run only about 1.3 times "
                        "the learning steps per second of their members run one by one, and "
                        "each member's story takes about 4 times as long, all lost at a stop "
                        "(docs/PERFORMANCE.md, session 16); without --lockstep, --workers runs "
                        "that many members at a time", layers)
    made = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        with _only_compare(out):
            if (out / STOP).exists():  # left by the stop that this command resumes from
                (out / STOP).unlink()
                log.warning("removed %s: the runs go on", out / STOP)
            t = time.perf_counter()
            todo = [m for m in todo if m.status(out) != "done"]
            if todo:
                _run(todo, out, workers, backend, address, on_progress, lockstep)
            return time.perf_counter() - t
    except BaseException:
        if made and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # no member began (Ray refused, the first story failed): no folder
        raise


@contextlib.contextmanager
def _only_compare(out: Path) -> Iterator[None]:
    """Hold OUT/.compare.lock while this comparison runs: a second compare on the same folder
    (which would train the same runs twice, or take away the first one's STOP) is refused.
    The lock goes with the process, however it ends. (Where fcntl is missing, no lock.)"""
    try:
        import fcntl
    except ImportError:
        yield
        return
    with open(out / LOCK, "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            pid = f.read().strip() or "?"
            raise ValueError(f"--out: {out} is in use by another compare (process {pid}); wait "
                             f"for it, or stop it (touch {out / STOP})") from None
        f.seek(0)
        f.truncate()
        f.write(str(os.getpid()))
        f.flush()
        try:
            yield
        finally:  # closing the file releases the lock
            (out / LOCK).unlink(missing_ok=True)


def _run(todo: list[Member], out: Path, workers: int, backend: str, address: str | None,
         on_progress: Callable[[int, int], None] | None, lockstep: bool) -> None:
    if lockstep and workers == 1:
        finished: list[int] = []

        def progress(*_) -> None:
            if on_progress is not None:
                on_progress(len(finished), len(todo) - len(finished))
        run_group(todo, out, on_finish=lambda i: (finished.append(i), progress()),
                  on_story=progress)
    elif backend == "local":
        run_local(todo, out, workers, on_progress, lockstep)
    else:
        from arm_reach.distributed import run_ray
        run_ray(run_order(todo, out), out, address, on_progress)
