"""One-line descriptions of a case's trains (``ttbi validate`` and ``ttbi sweep`` print them).

From the validated case alone (its :class:`solver.case.Consist`), so that describing a case costs no
more than validating it.
"""

from __future__ import annotations

from solver.case.library import HSLM_A
from solver.case.schema import Case, train_cases


def describe_train(case: Case) -> str:
    """One line naming the train of a one-train case, e.g. ``5 × full vehicle``, ``HSLM-A1 (50 moving axle
    forces)``, ``consist of 6 vehicles (full, half, moving_force)``."""
    train, consist = case.single_train, case.consist()
    if train.kind == "library" and train.library in HSLM_A:
        return f"{train.library} ({len(consist.axle_positions)} moving axle forces)"
    if train.kind == "axles":
        return f"{train.name or 'axle train'} ({len(consist.axle_positions)} moving axle forces)"
    models = sorted(set(consist.models))
    if len(models) == 1 and train.kind != "consist":
        name = f" {train.library}" if train.kind == "library" else ""
        return f"{len(consist.vehicles)} × {models[0]}{name} vehicle"
    return f"consist of {len(consist.vehicles)} vehicles ({', '.join(models)})"


def describe_trains(case: Case) -> str:
    """One line naming the train of a case, or each of its trains (``envelope of 10 trains (…)``)."""
    if not case.several_trains:
        return describe_train(case)
    return f"envelope of {len(case.trains)} trains (" + ", ".join(
        describe_train(sub) for _, sub in train_cases(case)) + ")"
