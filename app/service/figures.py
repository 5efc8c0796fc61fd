"""Every figure the API serves goes through :func:`render`: drawn by :mod:`solver.post.plots` (a time history's
panels, :data:`PANELS`, by :func:`solver.post.plots.plot_history`) on a new ``matplotlib.figure.Figure`` (never
pyplot), returned as PNG or SVG bytes (:data:`MEDIA`).  A plot against speed drawn in the dashboard's units
(``?units=display``, :mod:`app.display`) gets a km/h axis along the top."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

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

    def plot(self, history: dict) -> Axes:
        """This panel of the time history ``history`` on a new figure (:func:`solver.post.plots.plot_history`)."""
        return plots.plot_history(history, self.quantity, self.on, self.unit.scale, self.y_label, self.title)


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
