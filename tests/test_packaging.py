"""The package works away from the source tree, and without OpenGL."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_ships_assets_and_loads_the_arm_elsewhere(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(wheels), str(ROOT)], check=True)
    (wheel,) = wheels.glob("arm_reach-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "arm_reach/assets/arm_2dof.xml" in names
    assert "arm_reach/configs/paper.yaml" in names
    assert "arm_reach/shipped_agents/arm_2dof_simplification.pt" in names
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                    str(site), str(wheel)], check=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = ("import arm_reach, numpy as np; "
            "from arm_reach.config import load_config; "
            "env = arm_reach.make_env('arm_2dof', seed=0); ts = env.reset(); "
            "ts = env.step(np.zeros(2)); cfg = load_config('baseline'); "
            "print(arm_reach.__file__, ts.observation['observation'].shape, "
            "cfg.curriculum.condition)")
    env = {**os.environ, "PYTHONPATH": str(site), "MUJOCO_GL": "disable"}
    out = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, env=env, check=True,
                         capture_output=True, text=True).stdout
    path, shape, condition = out.split()[0], out.split()[1], out.split()[-1]
    assert Path(path).is_relative_to(site), path  # the installed wheel, not the checkout
    assert shape == "(7,)" and condition == "baseline"


def test_physics_never_loads_opengl():
    code = ("import sys, numpy as np, arm_reach; from arm_reach.training.run import train; "
            "env = arm_reach.make_env(); env.reset(); env.step(np.zeros(2)); "
            "gl = [m for m in sys.modules if any(k in m.lower() for k in "
            "('opengl', 'egl', 'glfw', 'osmesa'))]; print(gl)")
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                         text=True)
    assert out.stdout.strip() == "[]", out.stdout
    assert "GLFW" not in out.stderr
