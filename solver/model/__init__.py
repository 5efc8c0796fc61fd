"""The speed-independent model of a case: elements, trains, vehicles, track, assembly and bridge modes.

* :mod:`solver.model.elements` — Hermite beam element matrices;
* :mod:`solver.model.kinematics` — the wheels' shape functions as the train moves;
* :mod:`solver.model.trains` — a train's vehicles and axles;
* :mod:`solver.model.vehicles` — vehicle matrices (eqs. 9–11) and the wheel table;
* :mod:`solver.model.irregularity` — r(x) of the running surface;
* :mod:`solver.model.modes` — natural frequencies, Rayleigh damping, the deck-acceleration band;
* :mod:`solver.model.assembly` — the global matrices, monitors and :func:`build_model`.

The names below are loaded on first use, so that importing a light module of this package
(:mod:`solver.model.trains`, for ``ttbi validate``) does not pay for scipy and numba.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = ("BeamElement", "Model", "MonitorPoint", "build_model", "default_monitors", "monitor_specs")

__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'solver.model' has no attribute {name!r}")
    value = getattr(importlib.import_module("solver.model.assembly"), name)
    globals()[name] = value
    return value
