"""A case refined in time and in space, for convergence checks (:mod:`solver.post.convergence`).

``time = k`` multiplies ``analysis.time_step_refinement`` by k: at every speed the time grid
(:func:`solver.case.size.time_grid`) has exactly k times the steps over the passage that the rules give
(``time_steps``, Δt_max, the contact model's rule), so Δt is divided by k exactly.  The free-vibration tail
keeps its duration, so its steps scale too.

``space = k`` divides ``mesh.element_length`` by k and sets ``mesh.rail_element_length`` to the case's rail
element length (:func:`solver.case.size.rail_element_length`: given, or chosen by its rule) divided by k:
every node of the case's mesh is a node of the refined one, so monitors at nodes stay at the same points
(where a case leaves its monitors to the defaults, pin them first:
:func:`solver.post.convergence.convergence_cases`).
"""

from __future__ import annotations

from solver.case.schema import Case, parse_case
from solver.case.size import rail_element_length


def refined_case(case: Case, time: int = 2, space: int = 2) -> Case:
    """``case`` with Δt divided by ``time`` and the elements by ``space`` (module docstring), validated again.

    Raises
    ------
    CaseError
        Where the refined case breaks a limit of the case schema.
    """
    if time < 1 or space < 1:
        raise ValueError(f"refinement factors are whole numbers ≥ 1, got time={time}, space={space}")
    document = case.model_dump(mode="json")
    analysis, mesh = document["analysis"], document["mesh"]
    analysis["time_step_refinement"] *= time
    analysis["convergence_check"] = False
    mesh["element_length"] /= space
    if case.track is not None:
        mesh["rail_element_length"] = rail_element_length(case) / space
    return parse_case(document)
