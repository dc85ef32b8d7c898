"""The studies behind the documentation's tables and figures.

Each runs as `python -m hosm.studies.<name>`.

Their figures share two helpers: :func:`pyplot` (matplotlib on the Agg backend, imported on
first use, so that a study's tables need no matplotlib) and :func:`save_figure`.
"""
from pathlib import Path


def pyplot():
    """``matplotlib.pyplot`` on the non-interactive Agg backend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path):
    """Lay out ``fig``, write it to ``path`` (its folder made first, 110 dpi) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        The file; its suffix gives the format.

    Returns
    -------
    pathlib.Path
    """
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    if fig.get_layout_engine() is None:  # a figure made with its own layout keeps it
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    pyplot().close(fig)
    return Path(path)
