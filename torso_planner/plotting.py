"""Figures: matplotlib loaded on first use (headless), and one way to write a figure to disk."""
from __future__ import annotations

from pathlib import Path

from torso_planner.errors import InvalidInputError
from torso_planner.files import atomic_output

DPI = 120
"""Resolution of every PNG the project writes."""
IMAGE_SUFFIXES = (".png", ".pdf", ".svg")


def check_output_path(path, suffixes=IMAGE_SUFFIXES, argument: str = "path") -> Path:
    """``path`` as a Path with one of ``suffixes`` (else InvalidInputError); creates its directory."""
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise InvalidInputError(argument, f"file type must be one of {', '.join(suffixes)}, got {str(p)!r}")
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


def pyplot():
    """``matplotlib.pyplot`` on the headless Agg backend (imported here, on first use: it takes about
    0.3 s, which commands that draw nothing should not pay)."""
    import matplotlib          # heavy: only when a figure is drawn
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def new_figure(figsize):
    """A matplotlib ``Figure`` of ``figsize`` (w, h) [inch] on its own Agg canvas (no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg   # heavy: only when a figure is drawn
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, path, dpi: int = DPI) -> Path:
    """Write ``fig`` to ``path`` (.png/.pdf/.svg, atomically); returns the path."""
    out = check_output_path(path)
    with atomic_output(out) as tmp:
        fig.savefig(tmp, dpi=dpi, format=out.suffix.lower().lstrip("."))
    return out


def save_and_close(plt, fig, path, dpi: int = DPI, layout: dict | None = None) -> Path:
    """Lay out ``fig``, write it (``save_figure``) and close it; returns the path.

    ``layout``: fixed subplot parameters (``Figure.subplots_adjust``'s keywords) for a figure whose
    labels do not change size from one call to the next; None: the tight layout, computed from the
    drawn labels. Either is applied once and then fixed: ``tight_layout`` leaves a placeholder layout
    engine on the figure, which would make ``savefig`` draw the whole figure a second time (with
    rendering disabled) before drawing it for real; without the engine the same pixels are written
    after one draw. A fixed layout saves the tight layout's own measuring pass (about 0.1 s per figure)."""
    if layout is None:
        fig.tight_layout()
        fig.set_layout_engine(None)
    else:
        fig.subplots_adjust(**layout)
    try:
        return save_figure(fig, path, dpi=dpi)
    finally:
        plt.close(fig)
