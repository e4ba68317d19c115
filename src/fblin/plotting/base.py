"""The one place where plotting touches Matplotlib: figures without a GUI backend."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..exceptions import MissingDependencyError

__all__ = ["new_figure", "save_figure", "DPI"]

#: resolution of every PNG the package writes
DPI = 120


def new_figure(figsize: tuple[float, float]) -> Any:
    """A :class:`matplotlib.figure.Figure` with constrained layout (no pyplot, no backend needed).

    Raises
    ------
    MissingDependencyError
        Matplotlib is not installed (``pip install 'fblin[plot]'``).
    """
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise MissingDependencyError(
            f"fblin.plotting needs matplotlib ({exc}); install it with: pip install 'fblin[plot]'") from exc
    return Figure(figsize=figsize, layout="constrained")


def save_figure(fig: Any, path: str | Path) -> Path:
    """Write ``fig`` as a PNG at :data:`DPI`, creating the parent folders; return the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=DPI)
    return out
