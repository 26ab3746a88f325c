"""The `arm-reach` command line. Library code reports through callbacks; progress is drawn here."""

from __future__ import annotations

import argparse
import contextlib
import errno
import json
import logging
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

from arm_reach.errors import Terminated

EXIT_BAD_INPUT = 2


def _fmt(x) -> str:
    try:
        return f"{float(x):.2f}"
    except (TypeError, ValueError):
        return "-"


def _story_line(r: dict) -> str:
    """One finished story, from its `stories.csv` row (as written, or as read back)."""
    try:
        rate = f", {float(r['steps']) / float(r['wall_s']):,.0f} learning steps/s of wall time"
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        rate = ""
    return (f"story {r['story']}: {r['episodes']} episodes, {int(r['steps']):,} steps, "
            f"solved {bool(int(float(r['solved'])))}, reliability {_fmt(r['reliability'])}, "
            f"train {_fmt(r['train_success'])}, test {_fmt(r['test_success'])}{rate}")


def cmd_train(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from arm_reach.config import (
        ConfigError,
        MachineLacks,
        load_config,
        parse_override,
        sets_key,
        show,
    )
    from arm_reach.errors import NativeBuildError, TrainingDiverged
    from arm_reach.io import check_out, drop_unbegun
    from arm_reach.training.run import train
    from arm_reach.training.rundir import load_run_config

    if args.resume:
        if args.config or args.set or args.seed is not None or args.out is not None:
            raise ValueError("--resume continues the run in RUN_DIR with its own config.yaml; "
                             "drop CONFIG, --seed, --set and --out")
        run_dir = Path(args.resume)
        config = load_run_config(run_dir)
        if (run_dir / "agent.pt").is_file():  # a finished run is only read: its logs whole
            from arm_reach.report import check_run
            check_run(run_dir, config)
        else:
            check_out(run_dir, "--resume", folder=True)
        if args.arm is not None:  # (config.yaml is rewritten once the resume's checks pass)
            from arm_reach.training.run import moved_arm
            config = moved_arm(run_dir, config, args.arm)
    else:
        if args.arm is not None:
            raise ValueError("--arm: only with --resume (a run it names trained on an MJCF file "
                             "moved since); a new run takes --set env.arm=MJCF")
        overrides = list(args.set or [])
        if args.seed is not None:
            given = [t for t in overrides if sets_key(parse_override(t), "seed")]
            if given:
                raise ConfigError(f"--seed {args.seed} and --set {show(given[0])}: both set seed; "
                                  "give one")
            overrides.append(f"seed={args.seed}")
        config = load_config(args.config or "paper", overrides)
        run_dir = check_out(_default_out(config) if args.out is None else args.out, "--out",
                            folder=True)
    n_stories = config.stories
    done = 0
    if args.resume and (run_dir / "stories.csv").exists():
        from arm_reach.io import read_csv
        done = min(len(read_csv(run_dir / "stories.csv")), n_stories)
    bars: list = []  # drawn at the first episode, so that an error before it stands alone
    story_wins = [0, 0]  # successes, episodes in the story so far

    def bar(i: int):
        if not bars:
            bars.append(tqdm(total=n_stories, initial=done, unit="story", dynamic_ncols=True,
                             disable=args.quiet, position=0))
            bars.append(tqdm(unit="episode", dynamic_ncols=True, disable=args.quiet,
                             position=1, leave=False))
        return bars[i]

    def on_episode(r: dict) -> None:
        story_wins[0] += r["success"]
        story_wins[1] += 1
        episodes = bar(1)
        episodes.update(1)
        episodes.set_postfix_str(f"story {r['story']}: {r['phase']}, T_S {r['target_size']:.3f}, "
                                 f"success {story_wins[0] / story_wins[1]:.2f}, "
                                 f"learning steps {r['cum_steps']:,}", refresh=False)

    def on_story(r: dict) -> None:
        story_wins[:] = [0, 0]
        bar(1).reset()
        bar(0).update(1)
        bar(0).write(_story_line(r))

    # what this command found at --out: no folder, or an empty one (then it only adds to it)
    made = not args.resume and not run_dir.exists()
    emptied = not args.resume and run_dir.is_dir() and not any(run_dir.iterdir())
    try:
        try:
            train(config, run_dir, resume=bool(args.resume), on_episode=on_episode,
                  on_story=on_story)
        except ImportError as e:  # a Ctrl-C while a library loaded: a Ctrl-C, below
            if (stop := _as_interrupt(e)) is None:
                raise
            raise stop from None
    except Exception as e:
        ours = isinstance(e, (TrainingDiverged, NativeBuildError))  # made with one message
        if isinstance(e, (NativeBuildError, MachineLacks)) and args.resume:
            raise type(e)(f"{e}; but a run resumes only with the config it began with "
                          f"({run_dir / 'config.yaml'}): resume it on a machine that has what "
                          "it asks for, or train anew with the change") from None
        if (run_dir / "checkpoint.pt").is_file():
            if isinstance(e, TrainingDiverged):
                raise type(e)(f"{e}; the finished stories are kept in {run_dir}, but a resume "
                              "would compute the same run and stop here again: fix the "
                              "config, and train into a new --out") from None
            raise
        # nothing in it but what this command wrote before a story ended: leave it as found
        if (made or emptied) and drop_unbegun(run_dir, keep_folder=emptied) and ours:
            raise type(e)(f"{e}; no story had finished, and {run_dir} was left as it was "
                          "found") from None
        raise
    except KeyboardInterrupt as e:
        for b in bars:
            b.close()
        if (run_dir / "config.yaml").is_file():
            print(f"{_stopped(e)}; resume with: arm-reach train --resume {run_dir} (the story "
                  "in progress starts again)", file=sys.stderr)
        else:
            print(f"{_stopped(e)} before the run directory was made; nothing to resume",
                  file=sys.stderr)
        return _stop_code(e)
    finally:
        for b in bars:
            b.close()
    from arm_reach.io import read_json
    metrics = read_json(run_dir / "metrics.json")
    print(f"run written to {run_dir}")
    print(json.dumps(metrics, indent=2))
    return 0


def _default_out(config) -> Path:
    arm = Path(config.env.arm).stem
    return Path("runs") / f"{arm}_{config.curriculum.condition}_seed{config.seed}"


def cmd_evaluate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from arm_reach.io import check_out
    if args.out is not None:
        check_out(args.out, "--out", suffix=".json")  # the table is written as JSON

    from arm_reach.training.evaluate import evaluate_agent
    bars: list = []

    def on_done(finished: int, total: int) -> None:
        if not bars:
            bars.append(tqdm(total=total, unit="episode", dynamic_ncols=True,
                             desc="evaluating", leave=False))
        bars[0].n = finished
        bars[0].refresh()

    try:
        result = evaluate_agent(args.agent, out=args.out, on_done=on_done, arm=args.arm)
    finally:
        for b in bars:
            b.close()
    print(result["table"])
    print(f"written to {result['path']}")
    return 0


def cmd_video(args: argparse.Namespace) -> int:
    from arm_reach.render import (
        check_episodes,
        check_ffmpeg,
        check_frame_skip,
        check_size,
        probe_gl,
    )
    if args.episodes is not None:
        check_episodes(args.episodes)
    if args.frame_skip is not None:
        check_frame_skip(args.frame_skip)
    if args.story is not None and not args.curriculum:
        raise ValueError("--story: only with --curriculum (it picks the recorded story)")
    if args.curriculum and args.arm is not None:
        raise ValueError("--arm: not with --curriculum (it renders a run's recorded episodes "
                         "on the run's own env.arm)")
    if args.curriculum and args.story is None:
        raise ValueError("--curriculum needs --story K")
    if args.story is not None and args.story < 1:
        raise ValueError(f"--story: stories are numbered from 1, got {args.story}")
    if args.targets is not None:
        from arm_reach.video import parse_targets  # (imports no MuJoCo: before probe_gl)
        parse_targets(args.targets)
    for name in ("targets", "episodes"):
        if args.curriculum and getattr(args, name) is not None:
            raise ValueError(f"--{name}: not with --curriculum (it renders the episodes "
                             "recorded in the story)")
    from arm_reach.io import check_out
    if args.out is not None:
        check_out(args.out, "--out", suffix=".mp4")  # render.py writes H.264 in MP4
    check_size(args.size)
    if args.curriculum:
        if not (Path(args.source) / "config.yaml").is_file():
            raise FileNotFoundError(f"{args.source}: not a run directory (no config.yaml); "
                                    "--curriculum renders a run's recorded episodes")
        from arm_reach.training.recording import recording_path
        recording_path(Path(args.source), args.story)  # said before OpenGL is asked for
    else:
        from arm_reach.resources import resolve_agent
        resolve_agent(args.source)  # a missing agent is said before OpenGL is asked for
    check_ffmpeg()  # none that runs would be found only after the rollouts
    probe_gl()  # before MuJoCo loads: a broken OpenGL gives one clear message
    from arm_reach.video import curriculum_video, rollout_video
    if args.curriculum:
        path, info = curriculum_video(Path(args.source), args.story, args.out, size=args.size,
                                      camera=args.camera, frame_skip=args.frame_skip or 4)
    else:
        path, info = rollout_video(args.source, args.out, targets=args.targets or "8",
                                   episodes=args.episodes or 1, size=args.size, camera=args.camera,
                                   frame_skip=args.frame_skip or 1, arm=args.arm)
    print(f"{path}: {info['episodes']} episodes, {info['reached']} reached, "
          f"{info['frames']} frames")
    return 0


def cmd_layout(args: argparse.Namespace) -> int:
    from arm_reach.config import load_config
    from arm_reach.env import load_physics, target_layout
    from arm_reach.io import check_out
    from arm_reach.plots import check_format, plot_targets

    if args.out is not None:
        check_out(args.out, "--out")
        check_format(args.out, "--out")
    config = load_config(args.config or "paper", args.set or [])
    physics = load_physics(config.env.arm)
    train, test = target_layout(physics, config.layout)
    print(f"arm {config.env.arm}: reach {physics.reach:.3f} m, {len(train)} training and "
          f"{len(test)} test targets")
    if args.out:
        plot_targets(train, test, physics.reach, physics.base_position(), Path(args.out),
                     title=f"{Path(config.env.arm).stem}: targets")
        print(f"figure written to {args.out}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from arm_reach.compare import (
        check_workers,
        compare,
        members,
        new_stories,
        steps_done,
        stories_done,
    )
    from arm_reach.io import check_out
    from arm_reach.report import report

    if args.workers is not None and args.backend == "ray":
        raise ValueError("--workers: local processes only; on --backend ray the cluster's "
                         "CPUs decide how many members run at once: drop --workers (`ray start "
                         "--num-cpus N` sets a node's)")
    args.workers = 2 if args.workers is None else args.workers
    check_workers(args.workers)  # before the configs are read
    todo = members(args.config, args.seeds, [c.strip() for c in args.conditions.split(",")],
                   args.set or [], args.first_seed)
    out = check_out(args.out, "--out", folder=True)
    names = [m.name for m in todo]
    done0 = sum(m.status(out) == "done" for m in todo) if out.is_dir() else 0
    total = sum(m.config.stories for m in todo)
    bars: list = []  # drawn at the first progress report, so that an error before it stands alone
    shown = {n: (k, k) for n in names for k in [stories_done(out, [n])]}  # before this sitting
    # on a terminal the bar is redrawn at every report (2 s); into a log, once a minute
    every = 0.0 if sys.stderr.isatty() else 60.0
    drawn = [-every]

    def on_progress(done: int, running: int) -> None:
        for name, row in new_stories(out, shown):
            try:
                tqdm.write(f"{name} {_story_line(row)}")
            except (KeyError, TypeError, ValueError):  # a row it cannot show: the run goes on
                tqdm.write(f"{name} story {row.get('story', '?')} finished")
        n = stories_done(out, names)
        if not bars:  # resumed stories are the bar's start, so that its rate is this sitting's
            bars.append(tqdm(total=total, initial=n, unit="story", dynamic_ncols=True,
                             disable=args.quiet))
        bars[0].set_postfix_str(f"runs done {done0 + done}/{len(todo)}, running {running}, "
                                f"learning steps {steps_done(out, names):,}", refresh=False)
        if n != bars[0].n:
            bars[0].update(n - bars[0].n)  # draws the bar
            drawn[0] = time.monotonic()
        elif time.monotonic() - drawn[0] >= every:
            bars[0].refresh()
            drawn[0] = time.monotonic()

    try:
        wall = compare(todo, out, workers=args.workers, backend=args.backend,
                       address=args.address, on_progress=on_progress, lockstep=args.lockstep)
    finally:
        for b in bars:
            b.close()
    print(f"{len(todo)} runs in {out} ({wall / 60:.1f} min this time)")
    left = [m.name for m in todo if m.status(out) != "done"]
    if left:  # stopped at story boundaries (OUT/STOP)
        print(f"stopped as asked: {len(left)} runs unfinished ({', '.join(left)}); the same "
              "command resumes them")
    if stories_done(out, names) == 0:
        print("no story has finished yet, so there is no report")
        return 0
    print(f"report: {report(out)}")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from arm_reach.io import check_out
    from arm_reach.report import comparison_dir, report
    out = check_out(comparison_dir(args.comparison), "OUT_DIR", folder=True)  # results.md
    if args.figures is not None:
        check_out(args.figures, "--figures", folder=True)
    print(f"report: {report(out, figures=args.figures)}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from arm_reach.export import export
    from arm_reach.report import comparison_dir
    agent = Path(args.out)
    info = export(comparison_dir(args.comparison), args.condition, agent, args.member)
    print(f"{info['member']}: {info['chosen']}")
    print("final test success: " + ", ".join(f"{k} {'-' if v is None else f'{v:.2f}'}"
                                              for k, v in info["final_test_success"].items()))
    print(f"written: {agent}, {agent.with_suffix('.yaml')}, {agent.with_suffix('.json')}")
    return 0


def _close_bars() -> None:
    from tqdm import tqdm
    for b in list(getattr(tqdm, "_instances", ())):
        b.close()


class _Parser(argparse.ArgumentParser):
    """argparse's errors on one line, like every other error of the tool (no usage block);
    no abbreviated flags (`compare --seed 3` would be read as `--seeds 3`)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, allow_abbrev=False, **kwargs)

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}; see {self.prog} --help\n")


_ARM_HELP = ("the MJCF file the agent was trained on, moved since (it must compile to the same "
             "model; default: the agent's env.arm)")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="arm-reach",
        description="Task simplification for DDPG (Kerzel et al., IJCNN 2018) on MuJoCo arms.")
    p.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    from arm_reach.render import MAX_EPISODES
    from arm_reach.resources import data_dir
    packaged = ", ".join(sorted(f.stem for f in data_dir("configs").glob("*.yaml")))

    t = sub.add_parser("train", help="train one run (stories of Algorithm 1) into a run directory",
                       description="Train one run. CONFIG is a YAML file or a packaged config "
                       f"name ({packaged}); default: paper.")
    t.add_argument("config", nargs="?", help="YAML config or packaged name (default: paper)")
    t.add_argument("--out", help="run directory (default: runs/ARM_CONDITION_seedN)")
    t.add_argument("--seed", type=int, help="the run's seed (overrides the config)")
    t.add_argument("--set", action="append", metavar="KEY.SUB=VALUE",
                   help="override a config value, e.g. --set agent.hidden=[400] (repeatable)")
    t.add_argument("--resume", metavar="RUN_DIR",
                   help="continue a killed run from its last story checkpoint")
    t.add_argument("--arm", metavar="MJCF", help="with --resume: the MJCF file the run was "
                   "trained on, moved since (it must compile to the same model; config.yaml's "
                   "env.arm is rewritten to it)")
    t.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=cmd_train)

    e = sub.add_parser("evaluate", help="success table of a trained agent on train/test targets",
                       description="Evaluate a run directory, an agent file, or a shipped "
                       "agent's name, noise-free at the minimum target size.")
    e.add_argument("agent", metavar="RUN_DIR_OR_AGENT")
    e.add_argument("--out", help="JSON file to write (default: beside the agent)")
    e.add_argument("--arm", metavar="MJCF", help=_ARM_HELP)
    e.set_defaults(func=cmd_evaluate)

    c = sub.add_parser("compare", help="both conditions over several seeds, then the report",
                       description="Run every (condition, seed) member as an ordinary train run "
                       "in OUT/CONDITION_seedN; a rerun skips finished runs and resumes killed "
                       "ones. Ends with `arm-reach report OUT`. To stop without losing the "
                       "stories in progress, make a file OUT/STOP (`touch OUT/STOP`): each "
                       "run stops at the end of its story (not on Ray), and the same command "
                       "resumes them.")
    c.add_argument("config", help="YAML config or packaged name, e.g. quick")
    c.add_argument("--seeds", type=int, default=3,
                   help="seeds per condition (default 3): FIRST..FIRST+N-1")
    c.add_argument("--first-seed", type=int, default=0, metavar="FIRST",
                   help="the first seed (default 0); e.g. --seeds 6 --first-seed 6 for seeds "
                        "6..11, to replicate a result on new seeds")
    c.add_argument("--conditions", default="baseline,simplification",
                   help="comma-separated (default: baseline,simplification)")
    c.add_argument("--workers", type=int, default=None,
                   help="local processes at once (default 2); with --lockstep, the number of "
                   "lockstep groups, one process each; not with --backend ray, whose cluster's "
                   "CPUs decide")
    c.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="local processes (default) or an existing Ray cluster")
    c.add_argument("--address", help="Ray cluster address HOST:PORT (default: RAY_ADDRESS; "
                   "one of the two is needed with --backend ray)")
    c.add_argument("--lockstep", action="store_true",
                   help="train the members in lockstep, --workers groups of them, each group "
                   "in one process with one batched network (members must share agent.*, env.* "
                   "and memory.*); the fastest way to run many members with one hidden layer "
                   "on one machine (with two, run them without it in sessions of a few hours: "
                   "docs/PERFORMANCE.md, sessions 13 and 16)")
    c.add_argument("--out", default="runs/compare", help="output folder (default runs/compare)")
    c.add_argument("--set", action="append", metavar="KEY.SUB=VALUE",
                   help="override a config value for every member (repeatable)")
    c.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    c.set_defaults(func=cmd_compare)

    r = sub.add_parser("report", help="Figures 4-9 and results.md from a comparison folder")
    r.add_argument("comparison", metavar="OUT_DIR")
    r.add_argument("--figures", help="folder for the PNGs (default: OUT_DIR)")
    r.set_defaults(func=cmd_report)

    x = sub.add_parser("export", help="ship a comparison's median agent of one condition",
                       description="Copy one finished member of a comparison to an agent file, "
                       "with its config (.yaml) and final metrics (.json) beside it: by "
                       "default the member with the median final test success of the "
                       "condition (the lower middle one for an even count), which needs every "
                       "run of the condition finished.")
    x.add_argument("comparison", metavar="OUT_DIR", help="a comparison folder")
    x.add_argument("--condition", required=True, help="baseline or simplification")
    x.add_argument("--member", metavar="NAME", help="ship this member (e.g. baseline_seed3) "
                   "instead of the median one")
    x.add_argument("--out", required=True, help="agent file to write, e.g. "
                   "agents/arm_2dof_baseline.pt")
    x.set_defaults(func=cmd_export)

    v = sub.add_parser("video", help="render rollouts (or a story's curriculum) to MP4",
                       description="Render noise-free rollouts of a trained agent offscreen "
                       "(MUJOCO_GL=egl unless set) to an H.264 MP4 that plays in real time. "
                       "With --curriculum, render the episodes recorded while training story K "
                       "(config recording.stories) instead.")
    v.add_argument("source", metavar="RUN_DIR_OR_AGENT",
                   help="run directory, agent file, or shipped agent name")
    v.add_argument("--out", help="MP4 path (default: videos/NAME.mp4, NAME the run folder's "
                   "name, COMPARISON_RUN for a comparison's run, RUN_story_NNNN for a story "
                   "checkpoint, or the agent file's name; with --curriculum, NAME_storyK)")
    v.add_argument("--targets", help="train, test, all, or N targets spread over both "
                   "(default 8; not with --curriculum)")
    v.add_argument("--episodes", type=int, help=f"episodes per target, 1..{MAX_EPISODES} "
                   "(default 1; not with --curriculum)")
    v.add_argument("--size", type=int, default=480,
                   help="frame size in pixels, a multiple of 16, at most 4096")
    v.add_argument("--camera", default="top", help="camera name in the MJCF (default top)")
    v.add_argument("--arm", metavar="MJCF", help=_ARM_HELP)
    v.add_argument("--curriculum", action="store_true", help="render recorded training episodes")
    v.add_argument("--story", type=int, help="with --curriculum: the story (numbered from 1)")
    v.add_argument("--frame-skip", type=int, help="control steps per frame, 1..100 (default 1; "
                   "curriculum: 4)")
    v.set_defaults(func=cmd_video)

    g = sub.add_parser("layout", help="count and draw the training and test targets (Figure 2)")
    g.add_argument("config", nargs="?", help="YAML config or packaged name (default: paper)")
    g.add_argument("--set", action="append", metavar="KEY.SUB=VALUE", help="override a value")
    g.add_argument("--out", help="PNG to draw, e.g. docs/figures/targets_2dof.png")
    g.set_defaults(func=cmd_layout)
    for command in sub.choices.values():  # -v after the command, too
        command.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                             help="log at INFO level")
    return p


# the values `import mujoco` accepts for MUJOCO_GL on Linux (mujoco/__init__.py); another value
# makes the import raise, after GLFW has printed warnings of its own
_MUJOCO_GL = ("", "1", "disable", "disabled", "egl", "enable", "enabled", "false", "glfw", "off",
              "on", "osmesa", "true")


# file errors that are the input's fault (a path that cannot be used), not the machine's
_BAD_PATH = {errno.EACCES, errno.EPERM, errno.EISDIR, errno.ENOTDIR, errno.EROFS, errno.ENOENT,
             errno.EEXIST, errno.ENAMETOOLONG}

# positional or path arguments that an empty string would silently turn into a default
_PATHS = {"config": "CONFIG", "resume": "--resume", "agent": "RUN_DIR_OR_AGENT",
          "source": "RUN_DIR_OR_AGENT", "comparison": "OUT_DIR", "arm": "--arm"}


# a dotted config key in a message ("agent.hidden"): the message names its cause already
_CONFIG_KEY = re.compile(r"\b(env|layout|curriculum|story|memory|agent|evaluation|recording)"
                         r"\.[a-z_]+")


def _out_of_memory(args: argparse.Namespace, e: MemoryError) -> int:
    hint = ("; memory.capacity sets the size of a run's two replay memories"
            if args.command in ("train", "compare") and not _CONFIG_KEY.search(str(e)) else "")
    print(f"arm-reach {args.command}: error: out of memory: {e}{hint}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _in_a_run(filename) -> bool:
    """Whether a file error's path lies in a run directory that has begun (one with a
    config.yaml), so that a resume has something to keep."""
    if not filename:
        return False
    path = Path(os.fsdecode(filename)).absolute()
    try:
        return any((p / "config.yaml").is_file() for p in (path, *path.parents))
    except OSError:
        return False


def _as_interrupt(e: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C (or SIGTERM) behind `e`, if any: a Ctrl-C that lands while an extension
    module is being imported (mujoco, torch) comes out as ImportError('initialization failed')
    raised from it."""
    seen: set[int] = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


def _stopped(e: KeyboardInterrupt) -> str:
    return "terminated (SIGTERM)" if isinstance(e, Terminated) else "interrupted"


def _stop_code(e: KeyboardInterrupt) -> int:
    return 143 if isinstance(e, Terminated) else 130  # 128 + the signal's number


def _on_sigterm(signum, frame) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second one must not cut the clean-up short
    raise Terminated


@contextlib.contextmanager
def _sigterm_as_ctrl_c() -> Iterator[None]:
    """SIGTERM (a scheduler's stop, `kill PID`) stops a command as Ctrl-C does: a message, the
    resume command, the workers stopped, exit code 143; by default it would end the process at
    once, without a word and with its workers left running."""
    if threading.current_thread() is not threading.main_thread():  # only there may handlers go
        yield
        return
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv: list[str] | None = None) -> int:
    for stream in (sys.stdout, sys.stderr):  # a file name no locale can print (run\xff)
        if getattr(stream, "errors", None) == "strict" and hasattr(stream, "reconfigure"):
            with contextlib.suppress(ValueError, OSError):  # (a closed stream: left as it is)
                stream.reconfigure(errors="backslashreplace")  # not to fail finished work
    try:
        return _main(argv)
    except (KeyboardInterrupt, ImportError) as e:  # while the parser's imports ran
        if (stop := _as_interrupt(e)) is None:
            raise
        print(f"{_stopped(stop)} before the command began; nothing to resume", file=sys.stderr)
        return _stop_code(stop)


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    try:
        args, extra = parser.parse_known_args(argv)
        if extra:  # said by the command's own parser, so that the message names the command
            sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
            command = sub.choices[args.command]
            message = f"unrecognized arguments: {' '.join(extra)}"
            if "--set" in command._option_string_actions and any(
                    not w.startswith("-") and "=" not in w and w.endswith(("]", "}"))
                    for w in extra):
                message += (" (the end of a --set value split at a space? quote it, as in "
                            "--set 'agent.hidden=[400, 400]')")
            command.error(message)
    except SystemExit as e:  # --help, or a command line argparse refused (said already)
        return e.code if isinstance(e.code, int) else EXIT_BAD_INPUT
    for name in (*_PATHS, "out", "figures"):  # `--out=~/x`: no shell expands that "~"
        value = getattr(args, name, None)
        if isinstance(value, str) and value.startswith("~"):
            setattr(args, name, os.path.expanduser(value))
    for name, flag in _PATHS.items():
        value = getattr(args, name, None)
        if value is not None and not str(value).strip():
            print(f"arm-reach {args.command}: error: {flag}: an empty string; give a path or "
                  "a name (see --help)", file=sys.stderr)
            return EXIT_BAD_INPUT
    gl = os.environ.get("MUJOCO_GL")
    if args.command == "video" and gl is not None and gl.lower().strip() not in _MUJOCO_GL:
        print(f"arm-reach {args.command}: error: MUJOCO_GL={gl!r}: allowed are "
              f"{[v for v in _MUJOCO_GL if v]} (egl renders headless; disable for no "
              "rendering)", file=sys.stderr)
        return 4
    # set before MuJoCo loads: only `video` needs OpenGL, and keeps a user's own MUJOCO_GL;
    # the rest never render, so a MUJOCO_GL=egl set for videos cannot break them
    if args.command == "video":
        os.environ.setdefault("MUJOCO_GL", "egl")
    else:
        os.environ["MUJOCO_GL"] = "disable"
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if not args.verbose:  # MuJoCo's warnings reach the error message of an unstable run
        logging.getLogger("absl").setLevel(logging.ERROR)
    from arm_reach.config import ConfigError
    from arm_reach.errors import (
        NativeBuildError,
        RenderError,
        RunExistsError,
        TrainingDiverged,
        WorkerLost,
    )
    try:
        try:
            with _sigterm_as_ctrl_c():
                return args.func(args)
        except BaseException:
            _close_bars()  # an error's message starts on a line of its own
            raise
    except (RenderError, NativeBuildError) as e:
        print(f"arm-reach {args.command}: error: {e}", file=sys.stderr)
        return 4
    except WorkerLost as e:
        print(f"arm-reach {args.command}: error: {e}", file=sys.stderr)
        return 1
    except (ConfigError, FileNotFoundError, RunExistsError, ValueError) as e:
        print(f"arm-reach {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:  # a file that cannot be read or written: permissions, a folder
        where = f"{e.filename}: " if e.filename else ""
        kept = ("; finished stories are kept, and the same command resumes the rest"
                if args.command in ("train", "compare") and _in_a_run(e.filename) else "")
        print(f"arm-reach {args.command}: error: {where}{e.strerror or e}{kept}",
              file=sys.stderr)
        return EXIT_BAD_INPUT if e.errno in _BAD_PATH else 1
    except MemoryError as e:  # numpy's says how much was asked for
        return _out_of_memory(args, e)
    except TrainingDiverged as e:
        if args.command not in ("train", "compare"):  # evaluate, video: no training to stop
            print(f"arm-reach {args.command}: error: {e}", file=sys.stderr)
            return 3
        hint = ""
        if args.command == "compare":
            from arm_reach.io import is_run_dir
            out = Path(args.out)
            kept = out.is_dir() and any(is_run_dir(p) for p in out.iterdir())
            hint = ("; finished runs and stories are kept: fix the config, and give a new --out"
                    if kept else "; no story had finished, and nothing was kept")
        print(f"arm-reach {args.command}: training stopped: {e}{hint}", file=sys.stderr)
        return 3
    except RuntimeError as e:
        from arm_reach.errors import gpu_out_of_memory
        if (oom := gpu_out_of_memory(e)) is not None:
            return _out_of_memory(args, oom)
        if "MUJOCO_GL" not in str(e):
            raise
        print(f"arm-reach {args.command}: error: {e}", file=sys.stderr)  # mujoco's own check
        return 4
    except (KeyboardInterrupt, ImportError) as e:
        if (e := _as_interrupt(e)) is None:
            raise
        again = {"train": "before the run directory was made; nothing to resume",
                 "compare": "; finished runs are kept, and the same compare command again "
                            "resumes the others"}
        print(f"{_stopped(e)}{' ' if args.command == 'train' else ''}"
              f"{again.get(args.command, '')}", file=sys.stderr)
        return _stop_code(e)


if __name__ == "__main__":
    sys.exit(main())
