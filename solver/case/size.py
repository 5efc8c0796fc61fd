"""The size of a case from the case alone (pure arithmetic, nothing built): degrees of freedom, the time grid
at a speed, and the memory a speed's solve needs.  The solver's time grid is this one
(:func:`solver.sweep.time_grid`), and the service checks its limits with :func:`job_size` before it builds or
stores anything.

Rules used (the seams where a finer rule of the mesh or of the time step plugs in):

* mesh: every rail and bridge element has the length l = ``mesh.element_length``; 2 DOF (w, θ) per node;
* time step: ``analysis.time_steps`` equal steps over the passage, more where Δt_max asks, plus the free
  vibration tail (:func:`time_grid`);
* memory of the static reference (once per case): the loads and displacements of every structure DOF at every
  train position, Δx = l/10 apart (:func:`static_positions`), a few copies of each (``STATIC_COPIES``);
* memory of one speed: the state history u, u̇, ü of every DOF at every step (3 (N + 1) n_dof doubles) and the
  Woodbury table, rows of A_ss0⁻¹ at the running-surface DOFs (n_run × n_s doubles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from solver.case.schema import Case

DOUBLE = 8  # bytes
VEHICLE_DOF = 6  # most DOF of one vehicle (the full model: car body y, θ; two bogies y, θ) [-]
WHEELS_PER_VEHICLE = 4
STATIC_COPIES = 3  # n_s × positions arrays alive at once in the static reference (loads, displacements, measures)


@dataclass(frozen=True)
class TimeGrid:
    """Δt [s], the steps over the passage and those with the free vibration tail."""

    dt: float
    n_passage: int
    n_total: int


@dataclass(frozen=True)
class CaseSize:
    """What a case costs: DOF of the structure and of the vehicles, wheels, running-surface DOF (rows of the
    Woodbury table), the memory of its static reference [bytes] and, per speed, time steps and memory [bytes]."""

    n_structure: int
    n_vehicle: int
    n_wheels: int
    n_running: int
    static_memory: float
    steps: list[int]
    memory: list[float]

    @property
    def n_dof(self) -> int:
        return self.n_structure + self.n_vehicle

    @property
    def dof_steps(self) -> float:
        """DOF × time steps, summed over the speeds (the work of the job)."""
        return float(self.n_dof) * sum(self.steps)

    @property
    def peak_memory(self) -> float:
        """The most memory one step of the work needs: the static reference or the largest speed [bytes]."""
        return max(self.static_memory, max(self.memory, default=0.0))


def passage_time(case: Case, speed: float, distance: float) -> float:
    """Time [s] for the leading axle to travel ``distance`` [m] from rest position x = 0 at initial
    speed ``speed`` [m/s] with constant acceleration a: s = v t + a t²/2."""
    a = case.analysis.acceleration
    if abs(a) < 1e-12:
        return distance / speed
    return (-speed + math.sqrt(speed * speed + 2 * a * distance)) / a


def passage_length(case: Case) -> float:
    """From the leading axle at x = 0 until the trailing axle leaves the model [m]."""
    return case.model_length + case.consist().length


def time_grid(case: Case, speed: float) -> TimeGrid:
    """The time grid at ``speed`` [m/s]: ``time_steps`` over the passage (more if Δt_max asks), then the tail."""
    analysis = case.analysis
    T = passage_time(case, speed, passage_length(case))
    n = analysis.time_steps
    if analysis.dt_max:
        n = max(n, math.ceil(T / analysis.dt_max - 1e-9))
    dt = T / n
    tail = math.ceil(analysis.free_vibration_time / dt - 1e-9) if analysis.free_vibration_time > 0 else 0
    return TimeGrid(dt, n, n + tail)


def static_positions(case: Case) -> tuple[float, int]:
    """The train positions of the static reference: Δx = l/10 [m] and how many cover the passage."""
    dx = case.mesh.element_length / 10
    return dx, int(math.ceil(passage_length(case) / dx - 1e-9)) + 1


def _nodes(length: float, l: float) -> int:
    return round(length / l) + 1


def size_of_case(case: Case, speeds: list[float]) -> CaseSize:
    """:class:`CaseSize` of a one-train case at ``speeds`` [m/s] (an upper bound: supports fix a few DOF)."""
    l = case.mesh.element_length
    bridge_nodes = sum(_nodes(span, l) for bridge in case.bridges for span in bridge.spans)
    rail_nodes = _nodes(case.model_length, l) if case.track else 0
    n_structure = 2 * (bridge_nodes + rail_nodes)
    consist = case.consist()
    with_dof = [m for m in consist.models if m != "moving_force"]
    n_wheels = len(consist.axle_positions) + WHEELS_PER_VEHICLE * len(consist.vehicles)
    n_running = 2 * (rail_nodes or bridge_nodes)
    n_dof = n_structure + VEHICLE_DOF * len(with_dof)
    steps = [time_grid(case, v).n_total for v in speeds]
    table = n_running * n_structure if with_dof else 0
    memory = [DOUBLE * (3.0 * (n + 1) * n_dof + table) for n in steps]
    static = DOUBLE * STATIC_COPIES * n_structure * static_positions(case)[1]
    return CaseSize(n_structure, n_dof - n_structure, n_wheels, n_running, static, steps, memory)
