"""Cheap recordings of training episodes (joint angles per step, the target), for videos
rendered afterwards: recording needs no OpenGL and costs one small copy per step."""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from arm_reach.io import atomic_write_bytes


@dataclass
class EpisodeTrace:
    """What is needed to redraw an episode: joint angles after every step, the target."""
    qpos: list[np.ndarray] = field(default_factory=list)
    target_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    target_size: float = 0.01
    success: bool = False
    caption: str = ""

    def to_arrays(self) -> dict:
        return {"qpos": np.array(self.qpos), "target_position": self.target_position,
                "target_size": self.target_size, "success": self.success,
                "caption": self.caption}


def save_traces(path: Path, traces: list[EpisodeTrace]) -> None:
    buf = io.BytesIO()
    arrays = {}
    for i, t in enumerate(traces):
        for k, v in t.to_arrays().items():
            arrays[f"{i}/{k}"] = np.asarray(v)
    np.savez_compressed(buf, n=len(traces), **arrays)
    atomic_write_bytes(path, buf.getvalue())


def _damage(a: dict) -> str | None:
    """What is wrong with one episode's arrays `a`, as `save_traces` wrote them, or None."""
    q, t, size = a["qpos"], a["target_position"], a["target_size"]
    checks = [
        ("qpos", q.ndim == 2 and q.size > 0 and q.dtype.kind == "f" and np.isfinite(q).all(),
         "finite joint angles, one row a step"),
        ("target_position", t.shape == (3,) and t.dtype.kind == "f" and np.isfinite(t).all(),
         "three finite numbers"),
        ("target_size", size.shape == () and size.dtype.kind == "f" and 0 < size < np.inf,
         "a size in metres above 0"),
        ("success", a["success"].shape == () and a["success"].dtype == bool, "true or false"),
        ("caption", a["caption"].shape == () and a["caption"].dtype.kind == "U", "a text")]
    for key, ok, want in checks:
        if not ok:
            return f"{key} holds {np.array2string(a[key], threshold=4)[:60]}, where {want} belong"
    return None


def load_traces(path: Path) -> list[EpisodeTrace]:
    keys = ("qpos", "target_position", "target_size", "success", "caption")
    try:
        z = np.load(path)
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise ValueError("one array, not an .npz archive")
        with z:
            if int(z["n"]) < 1:  # train writes none such: a video of it would have no frame
                raise ValueError("it holds no episode")
            episodes = [{k: z[f"{i}/{k}"] for k in keys} for i in range(int(z["n"]))]
    except MemoryError:
        raise
    except Exception as e:  # noqa: BLE001 damage fails in many ways: zip, zlib, npy header
        raise ValueError(f"{path}: not a readable recording ({type(e).__name__}: {e}); it is "
                         "written by train for the stories in recording.stories") from None
    for i, a in enumerate(episodes):
        if (what := _damage(a)) is not None:
            raise ValueError(f"{path}: a damaged recording (episode {i}: {what}); it is written "
                             "by train for the stories in recording.stories")
    return [EpisodeTrace(qpos=list(a["qpos"]), target_position=a["target_position"],
                         target_size=float(a["target_size"]), success=bool(a["success"]),
                         caption=str(a["caption"])) for a in episodes]


def recording_path(run_dir: Path, story: int) -> Path:
    """RUN_DIR/recordings/story_NNNN.npz, or an error that lists the stories recorded."""
    path = Path(run_dir) / "recordings" / f"story_{story:04d}.npz"
    if path.is_dir():
        raise ValueError(f"{path}: a folder, where the recording of story {story} belongs; it "
                         "is written by train for the stories in recording.stories")
    if not path.is_file():
        have = sorted(p.stem for p in (Path(run_dir) / "recordings").glob("story_*.npz"))
        raise FileNotFoundError(f"{path}: no recording of story {story}; recorded: "
                                f"{have or 'none'} (config: recording.stories, recording.every)")
    return path
