"""The figure helpers every figure of breakmat uses: matplotlib's object API (no pyplot, no
global backend state, nothing to close), an atomic save (a temporary file, then a rename, so
a failed run never leaves a partial PNG), the plain-number log axis of the diameters, and the
colour map of a sequence of curves."""

from __future__ import annotations

from pathlib import Path

from ..io.atomic import atomic_path

__all__ = ["colours", "figure", "mm_axis", "save", "subplots"]


def figure(figsize=(6.4, 4.6), layout=None):
    """A :class:`matplotlib.figure.Figure` of its own (``layout``: e.g. ``"constrained"``)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout=layout)


def subplots(nrows: int = 1, ncols: int = 1, figsize=(6.4, 4.6), layout=None, **kw):
    """``(figure, axes)`` as :func:`matplotlib.pyplot.subplots` returns them, on a
    :func:`figure` of its own."""
    fig = figure(figsize, layout)
    return fig, fig.subplots(nrows, ncols, **kw)


def save(fig, path, dpi: int = 130, tight: bool = False) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (``tight``: lay it out first)."""
    path = Path(path)
    if tight:
        fig.tight_layout()
    with atomic_path(path, durable=False) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return path


def mm_axis(ax) -> None:
    """Plain numbers (0.1, 0.2, 1, 2) on a log diameter axis."""
    from matplotlib.ticker import FuncFormatter, LogLocator

    fmt = FuncFormatter(lambda x, _: f"{x:g}")
    ax.xaxis.set_major_formatter(fmt)
    ax.xaxis.set_minor_locator(LogLocator(subs=(2.0, 3.0, 5.0)))
    ax.xaxis.set_minor_formatter(fmt)


def colours(name: str = "plasma"):
    """The colour map ``name`` (a callable of [0, 1])."""
    import matplotlib

    return matplotlib.colormaps[name]
