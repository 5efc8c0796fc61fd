"""The speed-independent model of a case: elements, trains, vehicles, track, assembly and bridge modes.

* :mod:`solver.model.elements` — Hermite beam element matrices;
* :mod:`solver.model.kinematics` — the wheels' shape functions as the train moves;
* :mod:`solver.model.trains` — a train's vehicles and axles;
* :mod:`solver.model.vehicles` — vehicle matrices (eqs. 9–11) and the wheel table;
* :mod:`solver.model.irregularity` — r(x) of the running surface;
* :mod:`solver.model.modes` — natural frequencies, Rayleigh damping, the deck-acceleration band;
* :mod:`solver.model.assembly` — the global matrices, monitors and :func:`build_model`.
"""

from solver.model.assembly import BeamElement, Model, MonitorPoint, build_model, default_monitors

__all__ = ["BeamElement", "Model", "MonitorPoint", "build_model", "default_monitors"]
