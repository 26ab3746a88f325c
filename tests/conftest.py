import os

os.environ.setdefault("MUJOCO_GL", "disable")  # only rendering tests need OpenGL

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402

ARMS = ["arm_2dof", "arm_6dof", "jaco"]
ARM_CONFIGS = {"arm_2dof": "paper", "arm_6dof": "arm_6dof", "jaco": "jaco"}


@pytest.fixture(params=ARMS)
def arm(request) -> str:
    return request.param


def ik_2dof(target_xy: np.ndarray, l1: float = 0.1, l2: float = 0.1) -> np.ndarray:
    """Closed-form inverse kinematics of the planar arm (elbow solution with q1 > 0)."""
    x, y = target_xy
    c = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    q1 = np.arccos(np.clip(c, -1, 1))
    q0 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q1), l1 + l2 * np.cos(q1))
    return np.array([q0, q1])


def servo_to(env, q_goal: np.ndarray, max_steps: int = 2000):
    """Drive the servos toward joint angles `q_goal` at up to 1 degree per step; yields steps."""
    deg = np.deg2rad(env.task.config.action_deg)
    for _ in range(max_steps):
        err = q_goal - env.physics.data.ctrl
        wrap = ~env.physics.joint_limited()  # the short way round, where the joint allows it
        err[wrap] = np.angle(np.exp(1j * err[wrap]))
        ts = env.step(np.clip(err / deg, -1, 1))
        yield ts
        if ts.last():
            return


def ik(physics, target: np.ndarray, seed: int = 0, restarts: int = 8,
       tol: float = 1e-3) -> np.ndarray | None:
    """Damped least-squares inverse kinematics of the fingertip position, within the joint
    ranges; None if no restart converges. Works on any arm that follows the conventions."""
    import mujoco
    m, d = physics.model.ptr, physics.data.ptr
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "fingertip")
    dofs = m.jnt_dofadr[m.actuator_trnid[:, 0]]
    ranges = physics.joint_ranges()
    rng = np.random.default_rng(seed)
    jac = np.zeros((3, m.nv))
    for _ in range(restarts):
        q = rng.uniform(ranges[:, 0], ranges[:, 1])
        for _ in range(300):
            physics.set_pose(q)
            err = target - physics.fingertip_position()
            if np.linalg.norm(err) < tol:
                return q
            mujoco.mj_jacSite(m, d, jac, None, site)
            j = jac[:, dofs]
            q = np.clip(q + j.T @ np.linalg.solve(j @ j.T + 1e-4 * np.eye(3), err),
                        ranges[:, 0], ranges[:, 1])
    return None


def without_wall(rows: list[dict]) -> list[dict]:
    """CSV rows without their wall-clock column, the one thing two equal runs may differ in."""
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def assert_same_agent(a: Path, b: Path) -> None:
    """Two agent files hold bit-identical networks and optimiser states."""
    def tensors(x):
        if isinstance(x, torch.Tensor):
            return [x]
        if isinstance(x, dict):
            return [t for k in sorted(x) for t in tensors(x[k])]
        if isinstance(x, (list, tuple)):
            return [t for v in x for t in tensors(v)]
        return []
    ta, tb = (tensors(torch.load(p, weights_only=False)["agent"]) for p in (a, b))
    assert len(ta) == len(tb) > 0
    assert all(torch.equal(x, y) for x, y in zip(ta, tb))


def unstable_arm(tmp_path):
    """The 2-DoF arm with a servo too stiff for its Euler step: MuJoCo warns in the first
    episode (NaN acceleration), on every seed."""
    from arm_reach.resources import data_dir
    xml = (data_dir("assets") / "arm_2dof.xml").read_text()
    xml = xml.replace('integrator="implicitfast"', 'integrator="Euler"').replace(
        'timestep="0.002"', 'timestep="0.01"').replace('kp="2" dampratio="1"', 'kp="1e9"')
    path = tmp_path / "unstable.xml"
    path.write_text(xml)
    return path
