"""The case: the input contract, at the bottom of the solver's layers.

A case is parsed once, by :func:`parse_case` (or ``Case.model_validate``), into
:class:`Case`; everything above reads that.  This package imports nothing of
the solver but itself (pydantic and the train library's data; not numpy, so that ``ttbi validate``
stays light).

* :mod:`solver.case.base` — strict models, errors at a JSON path;
* :mod:`solver.case.library` — the train library's data (HSLM-A, Table 1);
* :mod:`solver.case.vehicle` — the vehicle models;
* :mod:`solver.case.consist` — a train resolved to its vehicles in running order;
* :mod:`solver.case.schema` — the case and its consistency rules;
* :mod:`solver.case.describe` — one-line descriptions of a case's trains;
* :mod:`solver.case.refine` — a case refined in time and space (convergence checks);
* :mod:`solver.case.upgrade` — stored case documents keep their meaning as the schema grows.
"""

from solver.case.base import DIVISION_RTOL
from solver.case.consist import Consist
from solver.case.library import HSLM_A, LIBRARY
from solver.case.schema import (
    AnyTrain,
    BridgeMonitor,
    Case,
    CaseError,
    Checks,
    Location,
    Newmark,
    RailMonitor,
    SpeedRange,
    VehicleMonitor,
    WilsonTheta,
    describe_errors,
    element_count,
    elements_in,
    json_path,
    load_case,
    modal_path_problem,
    parse_case,
    train_cases,
    uses_modal,
)
from solver.case.upgrade import upgrade_stored_case
from solver.case.vehicle import Vehicle

__all__ = [
    "DIVISION_RTOL", "HSLM_A", "LIBRARY", "AnyTrain", "BridgeMonitor", "Case", "CaseError", "Checks", "Consist",
    "Location", "Newmark", "RailMonitor", "SpeedRange", "Vehicle", "VehicleMonitor", "WilsonTheta",
    "describe_errors", "element_count", "elements_in", "json_path", "load_case", "modal_path_problem", "parse_case",
    "train_cases", "upgrade_stored_case",
    "uses_modal",
]
