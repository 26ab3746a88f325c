"""arm-reach: task simplification for DDPG (Kerzel et al., IJCNN 2018) on MuJoCo arms.

Importing the package loads no simulator and no OpenGL; `arm_reach.make_env` loads the
environment module on first use. Unless `MUJOCO_GL` is set, the environment modules set it to
"disable": nothing but rendering needs OpenGL (set `MUJOCO_GL=egl` before importing to render).
"""

__version__ = "0.1.0"
__all__ = ["make_env", "__version__"]


def __getattr__(name: str):
    if name == "make_env":
        from arm_reach.env import make_env
        return make_env
    raise AttributeError(f"module 'arm_reach' has no attribute {name!r}")
