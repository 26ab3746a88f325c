"""`arm-reach video`: evaluation rollouts of a trained agent, or a story's curriculum, as MP4."""

from __future__ import annotations

import numbers
from pathlib import Path

import numpy as np

from arm_reach.io import check_int, check_out, user_path
from arm_reach.render import (
    check_camera,
    check_episodes,
    check_frame_skip,
    check_size,
    probe_gl,
    render_traces,
    rollout,
)
from arm_reach.resources import resolve_agent
from arm_reach.training.recording import load_traces, recording_path
from arm_reach.training.rundir import run_name

# (MuJoCo and dm_control are imported where a video is made, not here: `arm-reach video`
# checks its arguments with `parse_targets` before it asks for OpenGL)

TARGET_SETS = ("train", "test", "all")


def parse_targets(which: str) -> str | int:
    """--targets: 'train', 'test', 'all', or a count >= 1 (its upper bound, the number of
    targets, is checked with the agent's layout, by `pick_targets`); from Python, a count may
    be an int."""
    if isinstance(which, numbers.Integral) and not isinstance(which, bool):
        which = str(which)
    if not isinstance(which, str):
        raise TypeError(f"--targets: train, test, all or a count, got {type(which).__name__} "
                        f"{which!r}")
    if not which.strip():
        raise ValueError("--targets: empty; allowed are train, test, all, or a number >= 1")
    if which in TARGET_SETS:
        return which
    try:
        n = int(which)
    except ValueError:
        raise ValueError(f"--targets: allowed are train, test, all or a count, got {which!r}"
                         ) from None
    if n < 1:
        raise ValueError(f"--targets: a count must be >= 1, got {n}")
    return n


def pick_targets(train: np.ndarray, test: np.ndarray, which: str) -> list[tuple[str, np.ndarray]]:
    """'train', 'test', 'all', or N: N targets spread evenly over train + test."""
    named = [("train", t) for t in train] + [("test", t) for t in test]
    n = parse_targets(which)
    if n == "train":
        return named[:len(train)]
    if n == "test":
        return named[len(train):]
    if n == "all":
        return named
    if n > len(named):
        raise ValueError(f"--targets: a count must be 1..{len(named)}, got {n}")
    return [named[i] for i in np.linspace(0, len(named) - 1, n).round().astype(int)]


def default_name(agent_path: Path) -> str:
    """A video's default name: a run's folder name for its agent.pt, RUN_story_NNNN for one of
    its story checkpoints, the file's own name for any other agent file (a shipped agent's).
    A comparison member's name is prefixed with its comparison folder's, so that the
    baseline_seed0 of two comparisons do not overwrite each other's video."""
    path = Path(agent_path).absolute()
    if path.name == "agent.pt":
        run, name = path.parent, path.parent.name
    elif path.parent.name == "checkpoints":
        run, name = path.parent.parent, f"{path.parent.parent.name}_{path.stem}"
    else:
        return path.stem
    return f"{run.parent.name}_{name}" if run_name(run.name) and run.parent.name else name


def rollout_video(source: str, out: Path | None, targets: str = "8", episodes: int = 1,
                  size: int = 480, camera: str = "top", seed: int = 0,
                  frame_skip: int = 1, arm: str | None = None) -> tuple[Path, dict]:
    """Noise-free rollouts at S_min from seeded start poses; returns the path and a summary.
    `arm`: the agent's MJCF moved elsewhere (`training.evaluate.open_agent`)."""
    from arm_reach.env import make_env, target_layout
    from arm_reach.errors import unstable_said
    from arm_reach.training.evaluate import check_fits, open_agent
    check_episodes(episodes)  # before the rollouts
    check_size(size)
    check_frame_skip(frame_skip)
    agent_path = resolve_agent(source)
    out = check_out(out or Path("videos") / f"{default_name(agent_path)}.mp4", "--out",
                    suffix=".mp4")
    agent, config, physics = open_agent(agent_path, arm)
    train, test = target_layout(physics, config.layout)
    env = make_env(config.env.arm, seed=seed, config=config.env)
    check_fits(agent_path, agent, env, config.env.arm)
    check_camera(env.physics.model.ptr, camera)  # before the rollouts
    picked = pick_targets(train, test, targets)
    probe_gl()  # OpenGL, too, before the rollouts, not after them
    s_min = config.curriculum.s_min
    traces = []
    with unstable_said():  # an arm's model edited since the run: one error, as train's
        for kind, target in picked:
            for k in range(episodes):
                traces.append(rollout(env, agent, target, s_min))
                t = traces[-1]
                outcome = f"reached in {len(t.qpos) - 1} steps" if t.success else "not reached"
                t.caption = (f"{kind} target r={np.linalg.norm(target[:2]):.3f} m, "
                             f"episode {k + 1}: {outcome}")
    frames = render_traces(env.physics, traces, out, size=size, camera=camera,
                           frame_skip=frame_skip, control_timestep=config.env.control_timestep)
    return out, {"episodes": len(traces), "reached": sum(t.success for t in traces),
                 "frames": frames}


def curriculum_video(run_dir: Path, story: int, out: Path | None, size: int = 480,
                     camera: str = "top", frame_skip: int = 4) -> tuple[Path, dict]:
    """The episodes recorded during training in story `story`, target growing and shrinking."""
    from arm_reach.env import load_physics
    from arm_reach.training.rundir import load_run_config
    check_int(story, "--story")
    check_size(size)
    check_frame_skip(frame_skip)
    run_dir = user_path(run_dir, "run_dir")
    config = load_run_config(run_dir)
    path = recording_path(run_dir, story)
    out = check_out(out or Path("videos") / f"{default_name(run_dir / 'agent.pt')}_story{story}"
                    ".mp4", "--out", suffix=".mp4")
    traces = load_traces(path)
    physics = load_physics(config.env.arm)
    nq = physics.model.nq
    for t in traces:  # a recording copied in from a run of another arm
        width = np.shape(t.qpos)[1:]
        if width != (nq,):
            raise ValueError(f"{path}: holds poses of {width[0] if width else 0} joint values "
                             f"(qpos), but the run's arm {config.env.arm!r} has {nq}; the "
                             "recording is of another arm")
    frames = render_traces(physics, traces, out, size=size, camera=camera,
                           frame_skip=frame_skip, control_timestep=config.env.control_timestep)
    return out, {"episodes": len(traces), "reached": sum(t.success for t in traces),
                 "frames": frames}
