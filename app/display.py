"""The units the dashboard shows, and the plots drawn in them (``?units=display`` on the plot routes).

The API works in SI: displacement m, acceleration m/s², bending moment N m, force N, speed m/s.
An engineer reads a deflection in mm, a moment in kN·m, a force in kN and a design speed in km/h,
so the dashboard shows those (:data:`UNITS`; speeds in m/s with km/h beside them), and the PNG and
SVG it downloads are drawn in the same units: :func:`in_units` scales a results document before
:mod:`solver.post.plots` draws it, and :func:`solver.post.plots.add_kmh_axis` adds a km/h axis along the
top of every plot against speed (:func:`app.service.figures.render`).  A figure filed from the dashboard
reads as the screen did.

``GET /dashboard/config.json`` (app/dashboard/routes.py) hands :data:`UNITS` to the page, so the
screen and the downloads take their units from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from solver.post import plots

#: ``si``: the API's units (the default of every plot route); ``display``: the dashboard's.
Units = Literal["si", "display"]


@dataclass(frozen=True)
class DisplayUnit:
    """A quantity as the dashboard shows it: ``shown = SI value × scale``, written ``symbol``."""

    label: str
    symbol: str
    scale: float


#: The dashboard's unit of each quantity of a results document (and of a time history).
UNITS = {
    "displacement": DisplayUnit(plots.QUANTITY_LABELS["displacement"], "mm", 1e3),
    "acceleration": DisplayUnit(plots.QUANTITY_LABELS["acceleration"], "m/s²", 1.0),
    "moment": DisplayUnit(plots.QUANTITY_LABELS["moment"], "kN·m", 1e-3),
    "contact": DisplayUnit("wheel–rail contact force", "kN", 1e-3),
    "running_safety": DisplayUnit("wheel unloading ratio ΔP/P", "–", 1.0),
}

#: The entries of a monitor's quantity (and of ``contact``) that carry its unit; DMFs are ratios.
DIMENSIONED = ("max", "min", "max_abs", "filtered_max_abs", "static_max", "static_min",
               "min_force", "max_force", "track_min_force", "track_max_force")


def _times(value, scale: float):
    if isinstance(value, list):
        return [None if v is None else v * scale for v in value]
    return None if value is None else value * scale


def _scaled(block: dict, unit: DisplayUnit) -> dict:
    return {**{k: _times(v, unit.scale) if k in DIMENSIONED else v for k, v in block.items()}, "unit": unit.symbol}


def in_units(document: dict, units: Units) -> dict:
    """The results document in ``units``: for ``display`` a copy whose monitors' displacements,
    accelerations and moments (with their static references) and contact forces are scaled to
    :data:`UNITS`, each block's ``unit`` the symbol shown; DMFs, speeds and the rest unchanged."""
    if units == "si":
        return document
    monitors = {name: {q: _scaled(v, UNITS[q]) if q in UNITS and isinstance(v, dict) else v for q, v in entry.items()}
                for name, entry in document["monitors"].items()}
    out = {**document, "monitors": monitors}
    if isinstance(document.get("contact"), dict):
        out["contact"] = _scaled(document["contact"], UNITS["contact"])
    return out



