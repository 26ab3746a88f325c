"""Rendering tests: each runs in a subprocess with MUJOCO_GL=egl (the rest of the suite runs
with OpenGL disabled). Skipped where no EGL context can be made."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from arm_reach.cli import main

ENV_EGL = {**os.environ, "MUJOCO_GL": "egl"}


def _egl_works() -> bool:
    code = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free()"
    return subprocess.run([sys.executable, "-c", code], env=ENV_EGL,
                          capture_output=True).returncode == 0


needs_egl = pytest.mark.skipif(not _egl_works(), reason="no EGL context on this machine")


def run_py(code: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code], env=ENV_EGL, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run"
    assert main(["train", "smoke", "--out", str(out), "-q", "--set", "story.count=1",
                 "--set", "recording.stories=[1]", "--set", "recording.every=4"]) == 0
    return out


@needs_egl
def test_video_mp4_written_and_read_back(smoke_run, tmp_path):
    mp4 = tmp_path / "v.mp4"
    proc = subprocess.run([sys.executable, "-m", "arm_reach.cli", "video", str(smoke_run),
                           "--out", str(mp4), "--targets", "2", "--size", "160"],
                          env=ENV_EGL, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    info = run_py(f"""
import json, numpy as np
import imageio.v2 as imageio
r = imageio.get_reader({str(mp4)!r})
meta = r.get_meta_data()
fr = [f for f in r]
print(json.dumps({{"n": len(fr), "shape": list(fr[0].shape), "fps": meta["fps"],
                   "std": float(np.std(fr[len(fr) // 2])), "codec": meta.get("codec")}}))
""")
    assert info["shape"] == [160, 160, 3] and info["fps"] == pytest.approx(100)
    assert info["codec"] == "h264"
    assert info["std"] > 5  # not a blank frame
    # 2 episodes of at most 100 steps (smoke), one frame per step, 0.3 s held at each end
    assert 2 * 30 < info["n"] <= 2 * (100 + 30)


@needs_egl
def test_target_pixel_area_grows_with_its_size():
    res = run_py("""
import json, numpy as np, mujoco
from arm_reach.env import load_physics
from arm_reach.render import make_renderer, SEEKING
p = load_physics("arm_2dof")
r = make_renderer(p.model.ptr, 240)
areas = []
for size in (0.01, 0.02, 0.04):
    p.set_target(np.array([0.0, -0.15, 0.0]), size)
    p.forward()
    r.update_scene(p.data.ptr, camera="top")
    img = r.render().astype(int)
    red = (img[..., 0] > 150) & (img[..., 1] < 110) & (img[..., 2] < 110)
    areas.append(int(red.sum()))
print(json.dumps(areas))
""")
    assert 0 < res[0] < res[1] < res[2]
    assert res[2] / res[1] == pytest.approx(4, rel=0.35)  # area ~ radius^2


@needs_egl
def test_gymnasium_face_renders_rgb_array_frames_and_names_its_one_mode(tmp_path):
    from arm_reach.resources import data_dir
    xml = (data_dir("assets") / "arm_2dof.xml").read_text()
    arm = tmp_path / "no_top.xml"
    arm.write_text("\n".join(ln for ln in xml.splitlines() if 'camera name="top"' not in ln))
    res = run_py("""
import json, gymnasium as gym, numpy as np
import arm_reach.gym
env = gym.make("ArmReach-v0", render_mode="rgb_array", target=[0.0, -0.15])
env.reset(seed=0)
first = env.render()
for _ in range(20):
    env.step(np.ones(2, np.float32))
later = env.render()
env.close()
try:  # gymnasium.make would wrap 'human' around 'rgb_array'; the class itself refuses it
    arm_reach.gym.ArmReachEnv(render_mode="human")
    refused = ""
except ValueError as e:
    refused = str(e)
try:  # an arm of the user's without the camera render() draws: refused when made
    arm_reach.gym.ArmReachEnv(arm=ARM, render_mode="rgb_array")
    no_top = ""
except ValueError as e:
    no_top = str(e)
print(json.dumps({"shape": first.shape, "dtype": str(first.dtype),
                  "colours": int(len(np.unique(first.reshape(-1, 3), axis=0))),
                  "moved": float(np.abs(first.astype(int) - later).mean()), "refused": refused,
                  "no_top": no_top}))
""".replace("ARM", repr(str(arm))))
    assert res["shape"] == [480, 480, 3] and res["dtype"] == "uint8"
    assert res["colours"] > 10 and res["moved"] > 0  # a scene, and the arm moved in it
    assert res["refused"] == "render_mode: allowed are None and 'rgb_array', got 'human'"
    assert res["no_top"] == ("render_mode='rgb_array' (it renders the camera 'top'): no camera "
                             "'top' in the model; allowed are ['oblique']")


@needs_egl
def test_recorded_training_episode_renders_one_frame_per_step(smoke_run, tmp_path):
    res = run_py(f"""
import json
from arm_reach.env import load_physics
from arm_reach.render import render_traces
from arm_reach.training.recording import load_traces
traces = load_traces({str(smoke_run / "recordings" / "story_0001.npz")!r})
n = render_traces(load_physics("arm_2dof"), traces[:1], {str(tmp_path / "c.mp4")!r},
                  size=96, hold_s=0.0)
import imageio.v2 as imageio
print(json.dumps({{"frames": n, "steps": len(traces[0].qpos) - 1,
                   "read": imageio.get_reader({str(tmp_path / "c.mp4")!r}).count_frames()}}))
""")
    assert res["frames"] == res["steps"] == res["read"]


def test_curriculum_recording_is_written_during_training(smoke_run):
    from arm_reach.io import read_csv
    from arm_reach.training.recording import load_traces
    traces = load_traces(smoke_run / "recordings" / "story_0001.npz")
    episodes = [e for e in read_csv(smoke_run / "episodes.csv") if e["story"] == "1"]
    assert len(traces) == len(range(0, len(episodes), 4))
    for k, tr in enumerate(traces):
        e = episodes[4 * k]
        assert len(tr.qpos) == int(e["steps"]) + 1  # the start pose, then one per step
        assert tr.target_size == pytest.approx(float(e["target_size"]))
        assert tr.success == (e["success"] == "1")
        assert np.all(np.isfinite(np.array(tr.qpos)))


@pytest.mark.parametrize("env", [{"MUJOCO_GL": "egl",
                                  "__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent.json",
                                  "EGL_PLATFORM": "device"},
                                 {"MUJOCO_GL": "disable"},
                                 # GLFW with no display makes a "context" with a warning only
                                 {"MUJOCO_GL": "glfw", "DISPLAY": "", "WAYLAND_DISPLAY": ""}])
def test_no_opengl_gives_one_message_and_no_file(smoke_run, tmp_path, env):
    mp4 = tmp_path / "none.mp4"
    proc = subprocess.run([sys.executable, "-m", "arm_reach.cli", "video", str(smoke_run),
                           "--out", str(mp4)], env={**os.environ, **env}, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 4
    assert "MUJOCO_GL" in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # no partial MP4, no temporary file


@needs_egl
@pytest.mark.parametrize("what", ["camera", "recording", "another arm"])
def test_bad_input_found_after_opengl_is_one_line_and_no_file(smoke_run, tmp_path, what):
    """The checks that need the model or the recording run after OpenGL is probed (MuJoCo must
    not load before it), so they are tested here, where rendering works."""
    if what == "camera":
        args, needle = [str(smoke_run), "--targets", "1", "--camera", "nope"], (
            "--camera: no camera 'nope' in the model; allowed are ['top'")
    else:
        from arm_reach.training.recording import EpisodeTrace, save_traces
        run = tmp_path / "run"
        run.mkdir()
        (run / "config.yaml").write_text((smoke_run / "config.yaml").read_text())
        (run / "recordings").mkdir()
        recording = run / "recordings" / "story_0001.npz"
        if what == "recording":
            recording.write_bytes(b"PK\x03\x04 cut short")
            needle = "story_0001.npz: not a readable recording"
        else:  # the poses of a 6-joint arm, in a run of the 2-DoF arm
            save_traces(recording, [EpisodeTrace(qpos=[np.zeros(6)] * 3)])
            needle = ("story_0001.npz: holds poses of 6 joint values (qpos), but the run's arm "
                      "'arm_2dof' has 2; the recording is of another arm")
        args = [str(run), "--curriculum", "--story", "1"]
    mp4 = tmp_path / "v.mp4"
    proc = subprocess.run([sys.executable, "-m", "arm_reach.cli", "video", *args, "--out",
                           str(mp4)], env=ENV_EGL, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and needle in err and "Traceback" not in err, err
    assert not mp4.exists() and not list(tmp_path.glob("*.mp4*"))


@needs_egl
def test_a_video_of_an_agent_whose_arm_went_unstable_is_one_error(tmp_path):
    """The arm's model file edited since the run (a servo now too stiff): refused by the
    agent file's model digest (exit 2); for an agent file from before the digest, the
    unstable simulation in one line, exit 3, as train says it. No MP4 either way."""
    import torch
    from conftest import unstable_arm

    from arm_reach.resources import data_dir
    arm, run, mp4 = tmp_path / "arm.xml", tmp_path / "run", tmp_path / "v.mp4"
    arm.write_text((data_dir("assets") / "arm_2dof.xml").read_text())
    assert main(["train", "smoke", "--out", str(run), "-q", "--set", f"env.arm={arm}",
                 "--set", "story.count=1", "--set", "evaluation.every=0"]) == 0
    arm.write_text(unstable_arm(tmp_path).read_text())
    argv = [sys.executable, "-m", "arm_reach.cli", "video", str(run), "--out", str(mp4),
            "--targets", "2"]
    proc = subprocess.run(argv, env=ENV_EGL, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert f"is not the one {run / 'agent.pt'} was trained on" in proc.stderr, proc.stderr
    state = torch.load(run / "agent.pt", weights_only=True)
    del state["model"]  # as agent files were written before session 24
    torch.save(state, run / "agent.pt")
    proc = subprocess.run(argv, env=ENV_EGL, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "video: error: the simulation went unstable" in proc.stderr, proc.stderr
    assert not mp4.exists()


def test_size_must_be_a_multiple_of_16():
    from arm_reach.render import make_renderer
    with pytest.raises(ValueError, match="multiple of 16"):
        make_renderer(None, 100)


@pytest.mark.parametrize("background", [0, 128, 255])
def test_caption_is_readable_on_any_background(background):
    from arm_reach.render import _caption
    frame = np.full((64, 320, 3), background, np.uint8)
    out = _caption(frame, "story 1, episode 3: adapt, T_S 0.034 m")
    band = out[:20].astype(int).sum(-1)
    assert band.max() - band.min() > 400  # white text against a dark band, whatever the scene
    np.testing.assert_array_equal(out[40:], frame[40:])  # the scene below is untouched


def test_default_video_names_tell_runs_of_two_comparisons_apart(tmp_path):
    from arm_reach.video import default_name
    a, b = tmp_path / "quick_a" / "baseline_seed0", tmp_path / "quick_b" / "baseline_seed0"
    assert default_name(a / "agent.pt") == "quick_a_baseline_seed0"
    assert default_name(b / "agent.pt") == "quick_b_baseline_seed0"
    assert default_name(b / "checkpoints" / "story_0005.pt") == "quick_b_baseline_seed0_story_0005"
    assert default_name(tmp_path / "runs" / "my_run" / "agent.pt") == "my_run"  # not a member
    assert default_name(tmp_path / "my_run" / "checkpoints" / "story_0002.pt") == (
        "my_run_story_0002")
    assert default_name(tmp_path / "agents" / "arm_2dof_simplification.pt") == (
        "arm_2dof_simplification")


@needs_egl
def test_default_video_names_follow_the_run_or_the_shipped_agent(smoke_run, tmp_path):
    for source, name in ((str(smoke_run), "run.mp4"),
                         ("arm_2dof_simplification", "arm_2dof_simplification.mp4")):
        proc = subprocess.run([sys.executable, "-m", "arm_reach.cli", "video", source,
                               "--targets", "1", "--size", "160", "--frame-skip", "10"],
                              env=ENV_EGL, capture_output=True, text=True, timeout=300,
                              cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        assert (tmp_path / "videos" / name).stat().st_size > 1000
    assert sorted(p.name for p in (tmp_path / "videos").iterdir()) == [
        "arm_2dof_simplification.mp4", "run.mp4"]


@pytest.mark.parametrize("kwargs,needle", [
    ({"episodes": 0}, "--episodes: must be 1..100 a target"),
    ({"size": 100}, "--size: must be a positive multiple of 16, got 100"),
    ({"frame_skip": 0}, "--frame-skip: must be 1..100"),
    # from Python, values of the wrong type: named, not an error deep in the renderer (or,
    # for a camera of None, the process ended by MuJoCo)
    ({"episodes": "1"}, "--episodes: an integer, got str '1'"),
    ({"size": 64.0}, "--size: an integer, got float 64.0"),
    ({"frame_skip": 2.5}, "--frame-skip: an integer, got float 2.5"),
    ({"camera": None}, "--camera: a camera's name (a str), got NoneType None; the model has "
                       "['top', 'oblique']"),
    ({"targets": 2.0}, "--targets: train, test, all or a count, got float 2.0"),
])
def test_the_video_api_checks_its_arguments_before_any_rollout(tmp_path, kwargs, needle):
    """Called from Python, not through the command line: the same errors, and no file (an
    MP4 of no episodes was once written, over the shipped video of the default --out)."""
    import re

    from arm_reach.video import rollout_video
    with pytest.raises((TypeError, ValueError), match=re.escape(needle)):
        rollout_video("arm_2dof_simplification", tmp_path / "v.mp4", **kwargs)
    assert list(tmp_path.iterdir()) == []


@needs_egl
def test_mujoco_gl_in_capitals_renders_as_in_small_letters():
    """MuJoCo and dm_control read only "egl": the probe passes the name on as they read it."""
    code = ("from arm_reach.render import probe_gl; probe_gl(); import os; "
            "print(os.environ['MUJOCO_GL'])")
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, "MUJOCO_GL": "EGL"},
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "egl", out.stderr[-2000:]


def test_the_video_api_asks_for_opengl_before_any_rollout(monkeypatch, tmp_path):
    """(This suite runs with MUJOCO_GL=disable: no rollout may run before that is said.)"""
    from arm_reach import video
    from arm_reach.errors import RenderError
    monkeypatch.setattr(video, "rollout",
                        lambda *a, **k: pytest.fail("rolled out before OpenGL was asked for"))
    with pytest.raises(RenderError, match="rendering needs OpenGL"):
        video.rollout_video("arm_2dof_simplification", tmp_path / "v.mp4", targets=1, size=16)
    assert list(tmp_path.iterdir()) == []


def test_a_model_without_a_camera_is_said_to_have_none():
    import mujoco

    from arm_reach.render import check_camera
    with pytest.raises(ValueError, match="--camera: the model defines no camera to render "
                                         "from; add a named <camera> to the MJCF"):
        check_camera(mujoco.MjModel.from_xml_string("<mujoco/>"), "top")


def test_a_count_of_targets_may_be_an_int_from_python():
    from arm_reach.video import parse_targets
    assert parse_targets(3) == parse_targets("3") == 3 and parse_targets(np.int64(2)) == 2
    with pytest.raises(TypeError, match="--targets: train, test, all or a count, got bool"):
        parse_targets(True)


def test_render_traces_refuses_no_episodes_and_writes_nothing(tmp_path):
    from arm_reach.env import load_physics
    from arm_reach.render import render_traces
    with pytest.raises(ValueError, match="no episodes to draw"):
        render_traces(load_physics("arm_2dof"), [], tmp_path / "v.mp4")
    assert list(tmp_path.iterdir()) == []


@needs_egl
@pytest.mark.parametrize("script", [
    "cat > /dev/null\nexit 0\n",  # takes every frame, writes nothing, says all went well
    "exit 1\n",  # gone before the first frame (no libx264, say)
])
def test_an_ffmpeg_that_fails_leaves_no_video_and_one_line(smoke_run, tmp_path, script):
    """imageio does not check how ffmpeg ended: the MP4 is opened before it takes --out's
    place, and a broken pipe to ffmpeg is one line, not imageio's page of command and log."""
    fake = tmp_path / "ffmpeg"
    fake.write_text("#!/bin/sh\n" + script)
    fake.chmod(0o755)
    out = tmp_path / "videos"
    out.mkdir()
    proc = subprocess.run([sys.executable, "-m", "arm_reach.cli", "video", str(smoke_run),
                           "--out", str(out / "v.mp4"), "--targets", "2", "--size", "64"],
                          env={**ENV_EGL, "IMAGEIO_FFMPEG_EXE": str(fake)}, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 4, proc.stderr
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert f"--out: {out / 'v.mp4'}: ffmpeg " in err and "IMAGEIO_FFMPEG_EXE" in err, err
    assert list(out.iterdir()) == []
