"""Rollout videos, rendered offscreen (EGL by default) to H.264 MP4 with imageio-ffmpeg.

The only module that needs OpenGL. Episodes are first recorded as joint trajectories (cheap,
no rendering: `EpisodeTrace`), then replayed kinematically and drawn. The target is drawn at
the radius that was scored, red while it is being sought and green once reached. One frame per
`frame_skip` control steps at 1 / (control period x frame_skip) frames per second: real time.
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from arm_reach.errors import RenderError, first_line
from arm_reach.io import atomic_path, check_int
from arm_reach.training.recording import EpisodeTrace

SEEKING = np.array([0.9, 0.1, 0.1, 0.55], np.float32)
REACHED = np.array([0.1, 0.85, 0.2, 0.8], np.float32)

GL_HELP = {
    "egl": "Debian: apt-get install libegl1 libgl1 libegl-mesa0 (Mesa's software EGL works "
           "without a GPU)",
    "osmesa": "Debian: apt-get install libosmesa6",
    "glfw": "GLFW needs a display (DISPLAY is unset, or names none that opens); for headless "
            "rendering use MUJOCO_GL=egl",
}


def rollout(env, agent, target: np.ndarray, size: float) -> EpisodeTrace:
    """One noise-free episode of `agent` from the env's next start pose, recorded."""
    env.task.target_position, env.task.target_size = target, size
    ts = env.reset()
    trace = EpisodeTrace(qpos=[env.physics.data.qpos.copy()],
                         target_position=np.array(target, float), target_size=size)
    while not ts.last():
        ts = env.step(agent.act(ts.observation["observation"]))
        trace.qpos.append(env.physics.data.qpos.copy())
    trace.success = ts.discount == 0.0
    return trace


def _gl_backend() -> str:
    return os.environ.get("MUJOCO_GL", "").strip().lower() or "glfw"


def _disabled(backend: str) -> bool:
    return backend in ("disable", "disabled", "off", "false", "0")


@functools.cache  # (a success once is one for the process: a video asks two or three times)
def probe_gl() -> None:
    """Draw one 16x16 frame of an empty model, before anything else loads MuJoCo where it can:
    a broken GL stack then gives one clear `RenderError`, not a traceback from deep in an
    import or after the rollouts."""
    backend = _gl_backend()
    if os.environ.get("MUJOCO_GL", backend) != backend and "mujoco" not in sys.modules:
        os.environ["MUJOCO_GL"] = backend  # MUJOCO_GL=EGL: dm_control reads only "egl"
    if _disabled(backend):
        raise RenderError("rendering needs OpenGL but MUJOCO_GL is set to "
                          f"{os.environ.get('MUJOCO_GL')!r}; set MUJOCO_GL=egl before arm_reach "
                          "or mujoco is imported (`arm-reach video` does so when it is unset)")
    import mujoco
    if not hasattr(mujoco, "GLContext"):  # MUJOCO_GL set after mujoco was imported without GL
        raise RenderError(f"MUJOCO_GL is {os.environ.get('MUJOCO_GL')!r} now, but MuJoCo was "
                          "loaded in this process without OpenGL (MUJOCO_GL=disable, the "
                          "default of arm_reach's environments); set MUJOCO_GL=egl before "
                          "arm_reach or mujoco is imported (in a notebook, restart its kernel)")
    try:  # a frame drawn, not only a context made: GLFW without a display only warns at that
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = mujoco.MjModel.from_xml_string("<mujoco/>")
            with mujoco.Renderer(model, 16, 16) as renderer:
                renderer.update_scene(mujoco.MjData(model))
                renderer.render()
    except Exception as e:  # the GL loaders fail in many ways: ImportError, OSError, ...
        raise RenderError(f"no OpenGL context could be made with MUJOCO_GL={backend} "
                          f"({type(e).__name__}: {first_line(e)}). "
                          f"{GL_HELP.get(backend, GL_HELP['egl'])}") from None


MAX_SIZE = 4096


MAX_FRAME_SKIP = 100  # at the 0.01 s control period: one frame a second


def check_frame_skip(frame_skip: int) -> None:
    """Control steps a frame: 1..MAX_FRAME_SKIP (fewer frames a second than one, and the
    codec writes an empty or broken file)."""
    check_int(frame_skip, "--frame-skip")
    if not 1 <= frame_skip <= MAX_FRAME_SKIP:
        raise ValueError(f"--frame-skip: must be 1..{MAX_FRAME_SKIP} (control steps a frame; "
                         f"{MAX_FRAME_SKIP} is one frame a second), got {frame_skip}")


MAX_EPISODES = 100  # a target's, in one video


def check_episodes(episodes: int) -> None:
    """Episodes a target: 1..MAX_EPISODES (none writes an empty MP4; every episode's poses are
    held until the video is written)."""
    check_int(episodes, "--episodes")
    if not 1 <= episodes <= MAX_EPISODES:
        raise ValueError(f"--episodes: must be 1..{MAX_EPISODES} a target (every episode's "
                         f"poses are held until the video is written), got {episodes}")


def check_size(size: int) -> None:
    """A frame size the video codec takes (a multiple of its 16-pixel blocks), or one error."""
    check_int(size, "--size")
    if size % 16 or size < 16:
        raise ValueError(f"--size: must be a positive multiple of 16, got {size}")
    if size > MAX_SIZE:  # past it, OpenGL's framebuffers and the frames' memory run out
        raise ValueError(f"--size: at most {MAX_SIZE} pixels, got {size}")


def check_ffmpeg() -> str:
    """The ffmpeg that will write the MP4 (IMAGEIO_FFMPEG_EXE's, else imageio-ffmpeg's own or
    the system's), refused before any rollout when there is none this machine can run."""
    import shutil

    import imageio_ffmpeg
    named = os.environ.get("IMAGEIO_FFMPEG_EXE")
    try:
        exe = imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        raise RenderError("no ffmpeg to write the MP4 with: imageio-ffmpeg has no binary of "
                          "its own here and none is on PATH; Debian: apt-get install ffmpeg, "
                          "or name one in IMAGEIO_FFMPEG_EXE") from None
    if shutil.which(exe) is None:
        if named:
            raise RenderError(f"IMAGEIO_FFMPEG_EXE={named!r}: no program this machine can "
                              "run; name an ffmpeg there, or unset it to use imageio-ffmpeg's "
                              "own")
        raise RenderError(f"imageio-ffmpeg's ffmpeg {exe!r} cannot be run here; Debian: "
                          "apt-get install ffmpeg, and name it in IMAGEIO_FFMPEG_EXE")
    return exe


@contextlib.contextmanager
def _ffmpeg_said(path: Path) -> Iterator[None]:
    """ffmpeg that stops taking frames (killed, a full disk, no libx264) is one line, not
    imageio's message of the command and its output."""
    try:
        yield
    except OSError as e:
        if "FFMPEG COMMAND" not in str(e):
            raise
        raise RenderError(f"--out: {path}: ffmpeg stopped taking frames "
                          f"({first_line(e)}); is the disk full, or does "
                          "this ffmpeg lack libx264? (IMAGEIO_FFMPEG_EXE names the one "
                          "used)") from None


def check_playable(video: Path, path: Path) -> None:
    """Refuse an MP4 that ffmpeg did not finish (imageio does not check how ffmpeg ended; an
    MP4's index is written last, so a disk that fills at the end leaves a file no player
    opens)."""
    import imageio_ffmpeg
    reader = imageio_ffmpeg.read_frames(str(video))
    try:
        next(reader)  # its header: ffmpeg finds the index, or says why not
    except (OSError, RuntimeError, StopIteration) as e:
        said = "it has no index (moov atom)" if "moov" in str(e) else first_line(e)
        raise RenderError(f"--out: {path}: ffmpeg wrote no playable video ({said}); is the "
                          "disk full? (IMAGEIO_FFMPEG_EXE names the ffmpeg used)") from None
    finally:
        reader.close()


def make_renderer(model, size: int):
    """A `mujoco.Renderer`, or a `RenderError` that names the backend and the fix."""
    check_size(size)
    probe_gl()
    import mujoco
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, size)
    model.vis.global_.offheight = max(model.vis.global_.offheight, size)
    return mujoco.Renderer(model, size, size)


def _caption(frame: np.ndarray, text: str) -> np.ndarray:
    """`text` in white on a dark band across the top: readable over any scene, sky or floor."""
    if not text:
        return frame
    from PIL import Image, ImageDraw  # pillow comes with matplotlib
    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    left, top, right, bottom = draw.textbbox((8, 6), text)
    band = np.asarray(img).copy()
    band[: bottom + 6] = (band[: bottom + 6] * 0.35).astype(np.uint8)  # darken under the text
    img = Image.fromarray(band)
    ImageDraw.Draw(img).text((8, 6), text, fill=(255, 255, 255))
    return np.asarray(img)


def check_camera(model, camera: str, flag: str = "--camera") -> None:
    """A camera name the MJCF does not define is refused, naming the ones it does."""
    import mujoco
    have = [model.camera(i).name for i in range(model.ncam)]
    if not isinstance(camera, str):  # (mj_name2id given None ends the process)
        raise TypeError(f"{flag}: a camera's name (a str), got {type(camera).__name__} "
                        f"{camera!r}; the model has {have}")
    if not have:
        raise ValueError(f"{flag}: the model defines no camera to render from; add a named "
                         "<camera> to the MJCF (docs/ASSETS.md: 'top' and 'oblique')")
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
        raise ValueError(f"{flag}: no camera {camera!r} in the model; allowed are {have}")


def render_traces(physics, traces: list[EpisodeTrace], path: Path, size: int = 480,
                  camera: str = "top", frame_skip: int = 1, hold_s: float = 0.3,
                  control_timestep: float = 0.01) -> int:
    """Draw `traces` into one MP4 at `path` (written whole or not at all); returns frames."""
    import imageio.v2 as imageio
    import mujoco

    model, data = physics.model.ptr, physics.data.ptr
    if not traces:  # an MP4 of no frames is a file no player opens
        raise ValueError(f"{path}: no episodes to draw")
    check_camera(model, camera)
    check_frame_skip(frame_skip)
    check_ffmpeg()
    renderer = make_renderer(model, size)
    target_site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "target")
    fps = 1.0 / (control_timestep * frame_skip)
    hold = int(round(hold_s * fps))
    frames = 0
    try:
        with atomic_path(path, suffix=".mp4") as tmp, _ffmpeg_said(path), imageio.get_writer(
                tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                quality=7, macro_block_size=16, pixelformat="yuv420p") as w:
            for tr in traces:
                physics.set_target(tr.target_position, tr.target_size)
                n = len(tr.qpos) - 1  # steps; qpos[0] is the start pose
                steps = list(range(frame_skip, n + 1, frame_skip))
                if not steps or steps[-1] != n:
                    steps.append(n)  # the final state is always drawn
                for i in steps:
                    last = i == n
                    model.site_rgba[target_site] = REACHED if tr.success and last else SEEKING
                    data.qpos[:] = tr.qpos[i]
                    mujoco.mj_forward(model, data)
                    renderer.update_scene(data, camera=camera)
                    frame = _caption(renderer.render(), tr.caption)
                    for _ in range(1 + (hold if last else 0)):
                        w.append_data(frame)
                        frames += 1
            w.close()  # ffmpeg has written all it will
            check_playable(tmp, path)  # before the MP4 takes the place of `path`
    finally:
        renderer.close()
        model.site_rgba[target_site] = SEEKING
    return frames
