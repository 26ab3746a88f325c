"""Arms built by code from an existing MJCF model (PyMJCF), so a third-party file is used as
it ships and never copied or edited. `add_conventions` adds what docs/ASSETS.md asks for: the
`base` name, a `fingertip` site, position servos, the mocap `target`, `reach`, cameras."""

from __future__ import annotations

import functools
from pathlib import Path

from dm_control import mjcf


def add_conventions(model: mjcf.RootElement, base: str, tip_body: str, tip_pos: list[float],
                    reach: float, kp: dict[str, float], frame: str = "spherical") -> None:
    model.find("body", base).name = "base"
    model.find("body", tip_body).add("site", name="fingertip", pos=tip_pos, size=[0.01],
                                     rgba=[1, 0.5, 0, 1], group=0)
    for joint in model.find_all("joint"):
        servo = model.actuator.add("position", name=joint.name, joint=joint,
                                   kp=kp.get(joint.name, kp["default"]), dampratio=1)
        if joint.range is not None:
            servo.ctrlrange = joint.range
    target = model.worldbody.add("body", name="target_body", mocap=True, pos=[0.3, 0, 0.3])
    # group 0: drawn by default (a model's own site defaults may hide their group, as Jaco's do)
    target.add("site", name="target", type="sphere", size=[0.03], rgba=[0.9, 0.1, 0.1, 0.55],
               group=0)
    model.custom.add("numeric", name="reach", data=[reach])
    model.custom.add("text", name="target_frame", data=frame)
    model.option.integrator = "implicitfast"
    vis = model.visual
    vis.__getattr__("global").offwidth, vis.__getattr__("global").offheight = 640, 640
    vis.quality.shadowsize, vis.quality.offsamples = 0, 0
    model.worldbody.add("light", name="top", pos=[0, 0, 3], dir=[0, 0, -1], castshadow=False)
    model.worldbody.add("geom", name="floor", type="plane", pos=[0, 0, -0.01], size=[2, 2, 0.01],
                        rgba=[0.85, 0.85, 0.85, 1], contype=0, conaffinity=0)
    model.worldbody.add("camera", name="top", pos=[0, 0, 2.8], xyaxes=[1, 0, 0, 0, 1, 0])
    model.worldbody.add("camera", name="oblique", pos=[1.8, -1.8, 1.6],
                        xyaxes=[0.707, 0.707, 0, -0.38, 0.38, 0.84])


def jaco() -> mjcf.RootElement:
    """The Kinova Jaco arm that ships inside dm_control (third_party/kinova), without hand."""
    import dm_control
    path = Path(dm_control.__file__).parent / "third_party" / "kinova" / "jaco_arm.xml"
    model = mjcf.from_path(str(path))
    model.model = "jaco"
    # the fingertip: 6 cm beyond the wrist site, along the tool axis (-z of the last link)
    add_conventions(model, base="b_base", tip_body="b_6", tip_pos=[0, 0, -0.06], reach=1.05,
                    kp={"joint_1": 5000, "joint_2": 5000, "joint_3": 5000, "default": 2500})
    return model


BUILDERS = {"jaco": jaco}


@functools.cache
def build_xml(name: str) -> tuple[str, dict]:
    """MJCF text and mesh assets of a built arm (built once per process)."""
    model = BUILDERS[name]()
    return model.to_xml_string(), model.get_assets()


__all__ = ["BUILDERS", "add_conventions", "build_xml", "jaco"]
