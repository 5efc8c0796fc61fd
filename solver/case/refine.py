"""A case refined in time and in space, for convergence checks (:mod:`solver.post.convergence`).

``time = k`` divides the time step by k where the case's rule allows it exactly: the time grid
(:func:`solver.case.size.time_grid`) has n = max(``analysis.time_steps``, ⌈T/Δt_max⌉) steps over the passage
T, so both ``time_steps`` and ``dt_max`` are scaled (k·n steps where ``time_steps`` governs; where ``dt_max``
governs ⌈k T/Δt_max⌉, which is k·n or k·n − 1, a step at most 1/(k n) longer than Δt/k).  The free-vibration
tail keeps its duration, so its steps scale too.

``space = k`` divides ``mesh.element_length`` by k: every node of the case's mesh is a node of the refined one,
so monitors at nodes stay at the same points (where a case leaves its monitors to the defaults, pin them first:
:func:`solver.post.convergence.convergence_cases`).
"""

from __future__ import annotations

from solver.case.schema import Case, parse_case


def refined_case(case: Case, time: int = 2, space: int = 2) -> Case:
    """``case`` with Δt divided by ``time`` and the elements by ``space`` (module docstring), validated again.

    Raises
    ------
    CaseError
        Where the refined case breaks a limit of the case schema (e.g. more than 1 000 000 time steps).
    """
    if time < 1 or space < 1:
        raise ValueError(f"refinement factors are whole numbers ≥ 1, got time={time}, space={space}")
    document = case.model_dump(mode="json")
    analysis, mesh = document["analysis"], document["mesh"]
    analysis["time_steps"] *= time
    if analysis.get("dt_max"):
        analysis["dt_max"] /= time
    analysis["convergence_check"] = False
    mesh["element_length"] /= space
    if mesh.get("rail_element_length"):  # a rail mesh of its own, where the case gives one
        mesh["rail_element_length"] /= space
    return parse_case(document)
