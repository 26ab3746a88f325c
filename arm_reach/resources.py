"""Where the packaged data lives: MJCF assets and default configs.

In a source checkout (or an editable install) they are the top-level `assets/` and `configs/`
folders; a built wheel carries them inside the package (see `pyproject.toml`).
"""

from __future__ import annotations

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


def resolve_arm(arm: str | Path) -> Path:
    """An arm name ("arm_2dof") or a path to an MJCF file -> the MJCF path."""
    path = Path(arm)
    if path.suffix == ".xml" or path.exists():
        if not path.is_file():
            raise FileNotFoundError(f"MJCF file not found: {path}")
        return path
    candidate = data_dir("assets") / f"{arm}.xml"
    if not candidate.is_file():
        raise ValueError(f"unknown arm {arm!r}: allowed are {asset_names()} "
                         "or a path to an MJCF file")
    return candidate
