"""Offscreen rendering speed (MUJOCO_GL=egl): frames per second at a given size with the
shipped scene settings (no shadows, no multisampling) and with MuJoCo's defaults, and the time
to render a story's curriculum video from a run's recording.

    MUJOCO_GL=egl python bench/render_speed.py [--size 480] [--frames 300]
        [--curriculum RUN_DIR --story K]
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402


def fps(arm: str, size: int, frames: int, defaults: bool) -> float:
    import mujoco

    from arm_reach.env import load_physics
    from arm_reach.render import make_renderer
    physics = load_physics(arm)
    model = physics.model.ptr
    if defaults:  # MuJoCo's own defaults: 4096 shadow map, 4x multisampling
        model.vis.quality.shadowsize, model.vis.quality.offsamples = 4096, 4
        model.light_castshadow[:] = 1
    renderer = make_renderer(model, size)
    rng = np.random.default_rng(0)
    data = physics.data.ptr
    t = time.perf_counter()
    for _ in range(frames):
        data.qpos[:] = rng.uniform(-3, 3, model.nq)
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera="top")
        renderer.render()
    out = frames / (time.perf_counter() - t)
    renderer.close()
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--arm", default="arm_2dof")
    p.add_argument("--size", type=int, default=480)
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--curriculum", help="a run directory with recordings/")
    p.add_argument("--story", type=int, default=1)
    args = p.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, "
          f"MUJOCO_GL={os.environ['MUJOCO_GL']}")
    for label, defaults in (("shipped scene (no shadows, no MSAA)", False),
                            ("MuJoCo defaults (shadows, 4x MSAA)", True)):
        print(f"{args.arm} {args.size}x{args.size} {label:<38}: "
              f"{fps(args.arm, args.size, args.frames, defaults):7.1f} frames/s")
    if args.curriculum:
        from arm_reach.video import curriculum_video
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            path, info = curriculum_video(Path(args.curriculum), args.story,
                                          Path(tmp) / "c.mp4", size=args.size)
            dt = time.perf_counter() - t
            mb = path.stat().st_size / 1e6
        print(f"curriculum video of story {args.story}: {info['episodes']} recorded episodes, "
              f"{info['frames']} frames, rendered and encoded in {dt:.1f} s "
              f"({info['frames'] / dt:.0f} frames/s), {mb:.1f} MB")


if __name__ == "__main__":
    main()
