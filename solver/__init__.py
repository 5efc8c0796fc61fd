"""Finite-element train–track–bridge interaction solver (Lou, Yu & Zeng 2007).

Units: SI throughout — m, kg, s, N, Pa; speeds in m/s; downward deflection
positive, measured from static equilibrium under self-weight.

Layers, each importing only those below it (docs/architecture.md):

1. :mod:`solver.case` — the case schema (the input contract);
2. :mod:`solver.model` — elements, trains, vehicles, track, assembly, modes;
3. :mod:`solver.solve` — the solution paths (direct, Woodbury, modal);
4. :mod:`solver.post` — measurements, signal filtering, results, envelope, code checks, plots;
5. :mod:`solver.sweep` and :mod:`solver.study` — speed sweeps and parametric studies.

The interface the CLI, API and worker use::

    case = parse_case(data)              # validate (raises CaseError)
    model = build_model(case)            # speed-independent matrices
    summary = case_summary(model)        # modes, static reference, warnings
    result = solve_speed(model, speed)   # peaks at one speed
    document = results_document(case, summary, [result, ...])
    document = run_sweep(case, workers=2, on_progress=print)

Names are loaded on first use, so that ``import solver`` (and ``ttbi validate``) does not pay for numba and
scipy until a model is built.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Public name → the module that defines it.
_EXPORTS = {
    "Case": "solver.case", "CaseError": "solver.case", "load_case": "solver.case", "parse_case": "solver.case",
    "Model": "solver.model", "build_model": "solver.model",
    "results_csv": "solver.post.results", "results_document": "solver.post.results",
    "case_summary": "solver.sweep", "run_sweep": "solver.sweep", "solve_history": "solver.sweep",
    "solve_speed": "solver.sweep", "static_reference": "solver.sweep",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'solver' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value
