"""Where the packaged data lives: MJCF assets and default configs.

In a source checkout (or an editable install) they are the top-level `assets/` and `configs/`
folders; a built wheel carries them inside the package (see `pyproject.toml`).
"""

from __future__ import annotations

import os
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_IN_WHEEL = {"assets": "assets", "configs": "configs", "agents": "shipped_agents"}


def data_dir(name: str) -> Path:
    """The folder `name` ("assets", "configs" or "agents") in the wheel or, failing that, the
    checkout (see pyproject.toml: the wheel carries agents/ as arm_reach/shipped_agents)."""
    for candidate in (_PACKAGE / _IN_WHEEL[name], _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"arm_reach data folder {name!r} not found beside {_PACKAGE}")


def asset_names() -> list[str]:
    """Names of the arms that ship with the package: MJCF files in assets/, built arms."""
    from arm_reach.env.arms import BUILDERS  # only on this (error-message) path
    return sorted([p.stem for p in data_dir("assets").glob("*.xml")] + list(BUILDERS))


def arm_key(arm: str) -> str:
    """env.arm as a config keeps it: an MJCF file (a name ending in .xml, or a file that exists)
    as an absolute path, so that a run's config.yaml works from any folder; an arm's name as
    it is. A leading `~` is the home folder (no shell expands it after `env.arm=`)."""
    if arm.startswith("~"):
        arm = os.path.expanduser(arm)
    path = Path(arm)
    if arm.strip() and not path.is_absolute() and (path.suffix == ".xml" or path.is_file()):
        return os.path.abspath(arm)
    return arm


def resolve_arm(arm: str | Path) -> Path:
    """An arm name ("arm_2dof") or a path to an MJCF file -> the MJCF path."""
    if not str(arm).strip():
        raise ValueError(f"env.arm: empty; allowed are {asset_names()} or a path to an MJCF "
                         "file")
    path = Path(os.path.expanduser(arm))  # (as `arm_key` keeps it)
    if path.suffix == ".xml" or path.exists():
        if path.is_dir():
            raise ValueError(f"env.arm: {path} is a folder; give an MJCF file, or one of "
                             f"{asset_names()}")
        if not path.is_file():
            packaged = (f" (the packaged arm of that name is env.arm: {path.stem})"
                        if path.stem in asset_names() else "")
            raise FileNotFoundError(f"env.arm: MJCF file not found: {path}{packaged}")
        return path
    candidate = data_dir("assets") / f"{arm}.xml"
    if not candidate.is_file():
        raise ValueError(f"env.arm: unknown arm {arm!r}: allowed are {asset_names()} "
                         "or a path to an MJCF file")
    return candidate


def resolve_agent(source: str | Path) -> Path:
    """RUN_DIR -> RUN_DIR/agent.pt; a file as it is; a name -> the shipped agents/NAME.pt."""
    if isinstance(source, bytes) or not isinstance(source, str | os.PathLike):
        raise TypeError(f"source: a run directory, an agent file or a shipped agent's name, "
                        f"got {type(source).__name__} {source!r}")
    if isinstance(source, str) and not source:  # Path("") is the current folder: not meant
        raise ValueError(f"{source!r}: an empty name; give a run directory, an agent file or "
                         "a shipped agent's name")
    path = Path(os.path.expanduser(source))
    if path.is_dir():
        folder, path = path, path / "agent.pt"
        if not path.is_file():
            from arm_reach.io import runs_in
            runs = runs_in(folder)
            if runs and not (folder / "config.yaml").is_file():
                raise FileNotFoundError(f"{source}: a folder of runs (a comparison's?), not a "
                                        f"run directory; give one of its runs, e.g. {runs[0]}")
            saved = sorted((folder / "checkpoints").glob("story_*.pt"))
            if saved:
                raise FileNotFoundError(f"{source}: no agent.pt: the run is not finished; its "
                                        "agent as it was at each story's end is in "
                                        f"checkpoints/, the latest {saved[-1]}")
            raise FileNotFoundError(f"{source}: no agent.pt (is the run finished?)")
        return path
    if path.is_file():
        return path
    try:
        shipped = data_dir("agents") / f"{path.stem}.pt"
        names = sorted(p.stem for p in data_dir("agents").glob("*.pt"))
    except FileNotFoundError:
        shipped, names = None, []
    if shipped is not None and shipped.is_file() and len(path.parts) == 1:
        return shipped
    raise FileNotFoundError(f"{source}: no such run directory or agent file; "
                            f"shipped agents are {names}")


def physical_memory() -> int | None:
    """Bytes of memory this machine has (None where the system does not say): a size no run
    can exceed, whatever else is running."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return None
