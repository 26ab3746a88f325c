"""Figures drawn with matplotlib (Agg: no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from arm_reach.io import atomic_write_bytes  # noqa: E402


def _format(path: Path) -> str:
    return Path(path).suffix.lstrip(".").lower() or "png"


def check_format(path: Path | str, flag: str) -> None:
    """A figure path whose ending matplotlib can write (none: PNG), or one error naming them."""
    from matplotlib.backend_bases import FigureCanvasBase
    kinds = sorted(FigureCanvasBase.get_supported_filetypes())
    if _format(Path(path)) not in kinds:
        raise ValueError(f"{flag}: a figure's file name ends in one of {kinds}, got "
                         f"{str(path)!r}")


def save_figure(fig, path: Path) -> None:
    import io
    buf = io.BytesIO()
    fig.savefig(buf, format=_format(path), dpi=120, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(Path(path), buf.getvalue())


def plot_targets(train: np.ndarray, test: np.ndarray, reach: float, base: np.ndarray,
                 path: Path, title: str = "") -> None:
    """The paper's Figure 2: reach, training targets (blue), test targets (black), top view."""
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.add_patch(plt.Circle(base[:2], reach, fill=False, ls="--", color="0.5", label="reach"))
    ax.scatter(*train[:, :2].T, s=40, facecolors="none", edgecolors="tab:blue",
               label=f"training targets ({len(train)})")
    ax.scatter(*test[:, :2].T, s=40, facecolors="none", edgecolors="k",
               label=f"test targets ({len(test)})")
    ax.plot(*base[:2], "s", color="0.3", label="base")
    ax.set_aspect("equal")
    lim = 1.1 * reach
    ax.set_xlim(base[0] - lim, base[0] + lim)
    ax.set_ylim(base[1] - lim, base[1] + 1.35 * lim)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or "Targets")
    ax.legend(loc="upper center", ncol=2, fontsize=8, frameon=False)
    save_figure(fig, path)
