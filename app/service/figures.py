"""Every figure the API serves goes through :func:`render`: drawn by :mod:`solver.post.plots` (or, for the panels
of a time history, by :func:`plot_history`) on a new ``matplotlib.figure.Figure`` (never pyplot), returned as
PNG or SVG bytes (:data:`MEDIA`)."""

from __future__ import annotations

import textwrap
from collections.abc import Callable

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from solver.post import plots

MEDIA = {"png": "image/png", "svg": "image/svg+xml"}

#: panel -> (title, monitors on, quantity, scale, axis label); "contact" is the wheels' min and max
PANELS = {
    "deck-displacement": ("Deck (and rail) displacement", ("bridge", "rail"), "displacement", 1e3,
                          "displacement [mm] (downward +)"),
    "deck-acceleration": ("Deck (and rail) acceleration", ("bridge", "rail"), "acceleration", 1.0,
                          "acceleration [m/s²]"),
    "car-acceleration": ("Car-body acceleration", ("vehicle",), "acceleration", 1.0, "acceleration [m/s²]"),
    "contact": ("Wheel–rail contact force over the wheels on the track", (), "contact", 1e-3, "contact force [kN]"),
}


def render(draw: Callable[[], Axes | Figure], fmt: str) -> bytes:
    """What ``draw()`` draws on a new figure (it returns the figure or its axes), as ``png`` or ``svg`` bytes."""
    drawn = draw()
    return plots.figure_bytes(drawn if isinstance(drawn, Figure) else drawn.figure, fmt)


def plot_history(h: dict, panel: str) -> Figure:
    """One panel of a time history document (:data:`PANELS`, in the units the dashboard shows) on a new figure."""
    title, kinds, quantity, scale, ylabel = PANELS[panel]
    fig = Figure(figsize=plots.FIGSIZE, layout="constrained")
    ax = fig.add_subplot()
    t = np.asarray(h["time"], dtype=float)
    if quantity == "contact":
        lines = [("min over the wheels", h["contact"]["min"]), ("max over the wheels", h["contact"]["max"])]
    else:
        lines = [(f"{name}{' (added)' if m['added'] else ''}", m[quantity]) for name, m in h["monitors"].items()
                 if m["on"] in kinds]
    for label, values in lines:
        ax.plot(t, np.asarray(values, dtype=float) * scale, linewidth=1.0, label=label)  # null: NaN, a gap
    if lines:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no monitor of this kind", transform=ax.transAxes, ha="center", va="center")
    name = textwrap.fill(textwrap.shorten(h.get("case_name", ""), 140), 70).replace("$", r"\$")
    ax.set_title(f"{title} at v = {h['speed']:g} m/s\n{name}", fontsize=9)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, linewidth=0.4, alpha=0.6)
    return fig
