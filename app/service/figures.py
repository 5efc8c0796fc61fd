"""Every figure the API serves goes through :func:`render`: drawn by :mod:`solver.post.plots` (or, for the panels
of a time history, by :func:`plot_history`) on a new ``matplotlib.figure.Figure`` (never pyplot), returned as
PNG or SVG bytes (:data:`MEDIA`).  A plot against speed drawn in the dashboard's units (``?units=display``,
:mod:`app.display`) gets a km/h axis along the top."""

from __future__ import annotations

import textwrap
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from app import display
from solver.post import plots

MEDIA = {"png": "image/png", "svg": "image/svg+xml"}

@dataclass(frozen=True)
class Panel:
    """A panel of the time history: the series of ``quantity`` of the monitors ``on`` (of ``contact``:
    the wheels' min and max), in the dashboard's unit of that quantity (:data:`app.display.UNITS`)."""

    title: str
    on: tuple[str, ...]
    quantity: str
    axis: str  # the y axis: what it shows, its unit added
    sign: str = ""  # the sign convention, if the axis needs one

    @property
    def unit(self) -> display.DisplayUnit:
        return display.UNITS[self.quantity]

    @property
    def y_label(self) -> str:
        return f"{self.axis} [{self.unit.symbol}]" + (f" ({self.sign})" if self.sign else "")


PANELS = {
    "deck-displacement": Panel("Deck (and rail) displacement", ("bridge", "rail"), "displacement",
                               "displacement", "downward +"),
    "deck-acceleration": Panel("Deck (and rail) acceleration", ("bridge", "rail"), "acceleration", "acceleration"),
    "car-acceleration": Panel("Car-body acceleration", ("vehicle",), "acceleration", "acceleration"),
    "contact": Panel("Wheel–rail contact force over the wheels on the track", (), "contact", "contact force"),
}


def render(draw: Callable[[], Axes | Figure], fmt: str, units: display.Units = "si") -> bytes:
    """What ``draw()`` draws on a new figure (it returns the figure or its axes), as ``png`` or ``svg`` bytes;
    a plot against speed in ``display`` units with a km/h axis along the top."""
    drawn = draw()
    if units == "display" and isinstance(drawn, Axes):
        plots.add_kmh_axis(drawn)
    return plots.figure_bytes(drawn if isinstance(drawn, Figure) else drawn.figure, fmt)


def plot_history(h: dict, name: str) -> Figure:
    """One panel of a time history document (:data:`PANELS`, in the units the dashboard shows) on a new figure."""
    panel = PANELS[name]
    fig = Figure(figsize=plots.FIGSIZE, layout="constrained")
    ax = fig.add_subplot()
    t = np.asarray(h["time"], dtype=float)
    if panel.quantity == "contact":
        lines = [("min over the wheels", h["contact"]["min"]), ("max over the wheels", h["contact"]["max"])]
    else:
        lines = [(f"{monitor}{' (added)' if m['added'] else ''}", m[panel.quantity])
                 for monitor, m in h["monitors"].items() if m["on"] in panel.on]
    for label, values in lines:
        ax.plot(t, np.asarray(values, dtype=float) * panel.unit.scale, linewidth=1.0, label=label)  # null: a gap
    if lines:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no monitor of this kind", transform=ax.transAxes, ha="center", va="center")
    case_name = textwrap.fill(textwrap.shorten(h.get("case_name", ""), 140), 70).replace("$", r"\$")
    ax.set_title(f"{panel.title} at v = {display.speed_text(h['speed'])}\n{case_name}", fontsize=9)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(panel.y_label)
    ax.grid(True, linewidth=0.4, alpha=0.6)
    return fig
