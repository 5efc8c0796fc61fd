"""The size of a case from the case alone (pure arithmetic, nothing built): degrees of freedom, the time grid
at a speed, and the memory a speed's solve needs.  The solver's time grid is this one
(:func:`solver.sweep.time_grid`), and the service checks its limits with :func:`job_size` before it builds or
stores anything.

Rules used (docs/theory.md, "Entry and exit", "Rail mesh", "Time step"):

* mesh: every bridge element has the length l = ``mesh.element_length``, every rail element
  l_r = ``mesh.rail_element_length`` or by default the largest l/n with β_r·l_r ≤ 0.35
  (:func:`rail_element_length`); 2 DOF (w, θ) per node;
* entry and exit (not under the paper preset): the rail continues on its bed beyond both ends of the modelled
  track by the train's length and a run-out of 7/β_r, before it by the pre-roll and after it by the
  free-vibration tail's travel (:func:`continuation`), so every wheel is on rail during the whole record;
* time step: ``analysis.time_steps`` equal steps over the passage, more where Δt_max asks, more where the
  contact model asks (:func:`contact_time_step`: 4 steps per rail element, β_r Δx ≤ 0.1 and 10 steps per period
  of a wheelset on its springs; unless ``force_time_steps`` or the paper preset), plus the free vibration tail
  (:func:`time_grid`);
* memory of the static reference (once per case): the loads and displacements of every structure DOF at every
  train position, Δx = l/10 apart (:func:`static_positions`), a few copies of each (``STATIC_COPIES``);
* memory of one speed: the state history u, u̇, ü at every step (3 (N + 1) doubles per DOF kept: every DOF,
  or with Hertz contact the vehicles' and those the monitors read, :func:`_monitor_dofs`) and the Woodbury
  table, rows of A_ss0⁻¹ at the running-surface DOFs, each over the window of columns where it has not decayed,
  bounded here by twice the train's reach on either side (n_run × min(n_s, 4 × reach) doubles,
  :func:`table_width`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from solver.case.schema import Case

DOUBLE = 8  # bytes
VEHICLE_DOF = 6  # DOF of one vehicle with rigid contact (car body y, θ; two bogies y, θ) [-]
WHEELS_PER_VEHICLE = 4  # and, with Hertz contact, as many wheelset DOFs
#: Largest β_r·l_r of the default rail mesh: the static deflection under a wheel anywhere in an element is then
#: within 0.15 % of Hetényi's Pβ/2k (cubic Hermite elements on the consistent bed; 0.5 % is reached at 0.53,
#: tests/solver/model/test_track.py).  The margin is for the wheels: the rail's stiffness varies along an element
#: by as much, and at the mesh frequency v/l_r the contact forces amplify it — on a uniform track at 200 m/s the
#: raw contact force strays 0.78 % from P at β_r·l_r = 0.30 (Example 1's default) and 2.1 % at 0.42.
BETA_L_MAX = 0.35
#: The rail continues beyond the train by RUN_OUT/β_r: a rail end's effect on the nearest wheel is e^−7 < 1e-3.
RUN_OUT = 7.0
#: Time-step rule of Hertz contact: at least STEPS_PER_ELEMENT steps while a wheel crosses a rail element, and
#: STEPS_PER_PERIOD steps per period of a wheelset on its Hertz springs over the rail on its bed.
STEPS_PER_ELEMENT = 4
STEPS_PER_PERIOD = 10
#: Largest β_r Δx (Δx the leading axle's travel between two samples) at which rail moments are read at the
#: crossings (solver.post.measure.surface_crossings): from stepped states (the reading within 0.5 %; Wilson-θ
#: reads high, +0.1–0.3 % at 0.075, +1 % at 0.13, +5 % at 0.25) and from the static reference's equilibria
#: (within 0.15 % at 0.28, 1.7 % at 0.56).  The contact model's time-step rule keeps β_r Δx within the first.
CROSSING_BETA_DX = 0.1
STATIC_CROSSING_BETA_DX = 0.3
#: Outside the paper preset the train rolls PRE_ROLL seconds on the rail's continuation before t = 0 (leading
#: axle at x = 0), from the static equilibrium there, so that the start-up has died out when the passage begins.
PRE_ROLL = 0.1
GRAVITY = 9.81  # standard gravity g [m/s²]
STATIC_COPIES = 3  # n_s × positions arrays alive at once in the static reference (loads, displacements, measures)


@dataclass(frozen=True)
class TimeGrid:
    """Δt [s], the steps over the passage and those with the free vibration tail, and the steps of the
    pre-roll before t = 0 (:data:`PRE_ROLL`; not part of the results)."""

    dt: float
    n_passage: int
    n_total: int
    n_pre: int = 0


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


def top_speed(case: Case, speed: float) -> float:
    """The fastest the train runs from ``speed`` [m/s] over the record, the passage and the free-vibration tail
    (more if it speeds up) [m/s]."""
    record = passage_time(case, speed, passage_length(case)) + case.analysis.free_vibration_time
    return speed + max(case.analysis.acceleration, 0.0) * record


def passage_length(case: Case) -> float:
    """From the leading axle at x = 0 until the trailing axle leaves the model [m]."""
    return case.model_length + case.consist().length


def rail_beta(case: Case) -> float:
    """β_r = (k_rb / (4 E_r I_r))^¼ of the rail on its bed [1/m] (0 without track or bed)."""
    track = case.track
    if track is None or track.bed.stiffness == 0:
        return 0.0
    return (track.bed.stiffness / (4 * track.rail.E * track.rail.I)) ** 0.25


def rail_element_length(case: Case) -> float:
    """l_r [m]: the case's ``mesh.rail_element_length``; else l under the paper preset or without a rail bed;
    else the largest l/n with β_r·l_r ≤ :data:`BETA_L_MAX`."""
    mesh = case.mesh
    if mesh.rail_element_length is not None:
        return mesh.rail_element_length
    beta = rail_beta(case)
    if case.paper or beta == 0:
        return mesh.element_length
    return mesh.element_length / math.ceil(beta * mesh.element_length / BETA_L_MAX - 1e-9)


def running_element_length(case: Case) -> float:
    """Length of the elements the wheels run on: the rail's, or the decks' without track [m]."""
    return rail_element_length(case) if case.track else case.mesh.element_length


def continuation(case: Case) -> tuple[int, int]:
    """Rail elements added before x = 0 and after the modelled track: none under the paper preset or without
    track; otherwise enough for the train's length and a run-out of RUN_OUT/β_r (every wheel on rail from
    the leading axle at x = 0 until the trailing axle has left the modelled track), before it for the pre-roll
    too and after it for the free-vibration tail (every wheel on rail until the record ends)."""
    if case.paper or case.track is None:
        return 0, 0
    beta = rail_beta(case)
    reach = case.consist().length + (RUN_OUT / beta if beta > 0 else 10.0)
    l_r = rail_element_length(case)
    n = math.ceil(reach / l_r - 1e-9)
    return n + round(pre_roll_room(case) / l_r), n + math.ceil(tail_length(case) / l_r - 1e-9)


def tail_length(case: Case) -> float:
    """How far the leading axle travels during the free-vibration tail at the case's fastest initial speed [m]
    (a braking train does not stop within it: the case's validation sees to that)."""
    t = case.analysis.free_vibration_time
    if t <= 0:
        return 0.0
    v = case.analysis.speeds.stop
    a = case.analysis.acceleration
    exit_speed = v + a * passage_time(case, v, passage_length(case))
    return exit_speed * t + a * t * t / 2


def pre_roll_length(case: Case) -> float:
    """How far the train rolls before t = 0 at the case's fastest initial speed [m] (0: none)."""
    if case.paper or case.track is None:
        return 0.0
    v = case.analysis.speeds.stop
    a = case.analysis.acceleration
    return v * PRE_ROLL - a * PRE_ROLL * PRE_ROLL / 2  # braking: faster before t = 0


def pre_roll_room(case: Case) -> float:
    """The rail continued before x = 0 for the pre-roll [m]: :func:`pre_roll_length` in whole rail elements and one
    more, so that the pre-roll's whole steps fit at the fastest speed too (a wheel travels at most l_r/4 a step
    under the contact model's rule); 0 without a pre-roll."""
    length = pre_roll_length(case)
    if length <= 0:
        return 0.0
    l_r = rail_element_length(case)
    return (math.ceil(length / l_r - 1e-9) + 1) * l_r


def hertz_constant(wheel_radius: float) -> float:
    """G = 4.57 R_w^−0.149 × 10⁻⁸ [m/N^⅔] of the Hertzian contact δ = G R^⅔ of one wheel."""
    return 4.57e-8 * wheel_radius ** -0.149


def static_wheel_loads(m_w: float, m_t: float, m_c: float, L1: float, L2: float) -> tuple[float, float]:
    """Static wheel load P_h [N] (eq. 28) on the rear bogie's wheels, (m_w + m_t/2 + m_c/2 · L2/(L1+L2)) g, and
    on the front bogie's (L1 in place of L2); masses [kg], L1, L2 [m] from the car-body CG to the rear and front
    bogies."""
    return ((m_w + m_t / 2 + m_c / 2 * L2 / (L1 + L2)) * GRAVITY,
            (m_w + m_t / 2 + m_c / 2 * L1 / (L1 + L2)) * GRAVITY)


def crossings_readable(beta_dx: float, limit: float = CROSSING_BETA_DX) -> bool:
    """Whether samples β_r Δx = ``beta_dx`` apart are close enough to read the rail moment at the crossings."""
    return beta_dx <= limit * (1 + 1e-9)


def contact_time_step(case: Case, speed: float) -> float | None:
    """The largest Δt [s] the contact model allows at ``speed`` [m/s], or None (the paper preset, moving forces,
    rigid contact without track).  At the passage's top speed, with track: STEPS_PER_ELEMENT steps while a wheel
    crosses a rail element (the mesh excites the wheel–rail system at v/l_r; a wheel glued to the rail, rigid
    contact, follows its curvature v²N″, which jumps at every node) and a wheel's travel a step
    Δx ≤ CROSSING_BETA_DX/β_r (the rail moment read where the wheels cross); with Hertz contact, also
    STEPS_PER_PERIOD per period of the stiffest wheelset (m_w) on its two Hertz springs (linearised at δ0:
    k_H = 2 · 3/2 · (P_h/2)^⅓ / G) in series with the rail on its bed (static point stiffness 2 k_rb/β_r)."""
    sprung = [block for block, _ in case.consist().vehicles if block.model != "moving_force"]
    if case.paper or not sprung:
        return None  # (moving forces have no contact to resolve)
    beta = rail_beta(case)
    dt = math.inf
    if case.track:
        dx = rail_element_length(case) / STEPS_PER_ELEMENT
        dt = (min(dx, CROSSING_BETA_DX / beta) if beta > 0 else dx) / top_speed(case, speed)
    if case.hertz:
        G = hertz_constant(case.wheel_radius)
        for block in sprung:
            g = block.geometry
            m_w, m_t, m_c = block.wheelset.mass, block.bogie.mass, block.car_body.mass
            for P in static_wheel_loads(m_w, m_t, m_c, g.L1, g.L2):  # each bogie's
                k_H = 2 * 1.5 * (P / 2) ** (1 / 3) / G  # two wheels, dR/dδ at δ0 = G (P/2)^⅔
                k = 1 / (1 / k_H + beta / (2 * case.track.bed.stiffness)) if beta > 0 and case.track else k_H
                dt = min(dt, 2 * math.pi * math.sqrt(m_w / k) / STEPS_PER_PERIOD)
    return dt if math.isfinite(dt) else None


def time_grid(case: Case, speed: float) -> TimeGrid:
    """The time grid at ``speed`` [m/s]: ``time_steps`` over the passage (more if Δt_max or the contact model
    asks, :func:`contact_time_step`), times ``time_step_refinement``, then the tail."""
    analysis = case.analysis
    T = passage_time(case, speed, passage_length(case))
    n = case_steps(case, speed)
    rule = contact_time_step(case, speed)
    if rule is not None and not analysis.force_time_steps:
        n = max(n, math.ceil(T / rule - 1e-9))
    n *= analysis.time_step_refinement
    dt = T / n
    tail = math.ceil(analysis.free_vibration_time / dt - 1e-9) if analysis.free_vibration_time > 0 else 0
    return TimeGrid(dt, n, n + tail, _pre_roll_steps(case, speed, dt))


def time_step_warning(case: Case, speed: float) -> dict | None:
    """``{"code", "text"}`` where the contact model's time-step rule changed the case's steps at ``speed``
    (``dt_refined``) or would have and ``force_time_steps`` kept them (``coarse_dt_contact``); else None."""
    rule = contact_time_step(case, speed)
    if rule is None:
        return None
    T = passage_time(case, speed, passage_length(case))
    asked, needed = case_steps(case, speed), math.ceil(T / rule - 1e-9)
    if needed <= asked:
        return None
    rules = [f"{STEPS_PER_ELEMENT} steps per rail element of {rail_element_length(case):.4g} m and a wheel's "
             f"travel a step within {CROSSING_BETA_DX:g}/β_r"] if case.track else []
    if case.hertz:
        rules.append(f"{STEPS_PER_PERIOD} steps per period of a wheelset on its Hertz springs")
    why = f"Δt ≤ {rule * 1e3:.3g} ms: {', '.join(rules)}"
    if case.analysis.force_time_steps:
        return {"code": "coarse_dt_contact", "text": (
            f"the case's {asked} steps (Δt = {T / asked * 1e3:.3g} ms) are kept (force_time_steps) although the "
            f"contact model asks for {needed} ({why}): contact forces and car-body accelerations are coarse")}
    refinement = case.analysis.time_step_refinement
    run = f", then × time_step_refinement {refinement}: {needed * refinement} steps run" if refinement > 1 else ""
    return {"code": "dt_refined", "text": (
        f"the case's {asked} steps (Δt = {T / asked * 1e3:.3g} ms) were refined to {needed} for the contact model "
        f"({why}{run}); give analysis.force_time_steps to keep them")}


def _pre_roll_steps(case: Case, speed: float, dt: float) -> int:
    """Steps of the pre-roll at ``speed``: PRE_ROLL seconds, fewer where the rail's continuation (sized for the
    case's fastest speed) ends sooner or where an accelerating train would have run at less than half its
    initial speed."""
    room = pre_roll_room(case)
    a = case.analysis.acceleration
    n = math.ceil(PRE_ROLL / dt - 1e-9) if room > 0 else 0
    if a > 0:
        n = min(n, math.floor(speed / (2 * a * dt)))
    while n > 0 and speed * n * dt - a * (n * dt) ** 2 / 2 > room * (1 + 1e-9):
        n -= 1
    return n


def case_steps(case: Case, speed: float) -> int:
    """The steps over the passage the case asks for: ``time_steps``, more if Δt_max asks."""
    analysis = case.analysis
    n = analysis.time_steps
    if analysis.dt_max:
        n = max(n, math.ceil(passage_time(case, speed, passage_length(case)) / analysis.dt_max - 1e-9))
    return n


def static_positions(case: Case) -> tuple[float, int]:
    """The train positions of the static reference: Δx = l/10 [m] and how many cover the passage."""
    dx = case.mesh.element_length / 10
    return dx, int(math.ceil(passage_length(case) / dx - 1e-9)) + 1


def _nodes(length: float, l: float) -> int:
    return round(length / l) + 1


def _monitor_dofs(case: Case) -> int:
    """At most the structure DOFs the monitors read: a node and the two elements beside it, each with the beam
    on the other side of the bed (n rail elements over a deck element)."""
    n_sub = round(case.mesh.element_length / rail_element_length(case)) if case.track else 1
    count = len(case.monitors) if case.monitors else 2 * sum(len(b.spans) for b in case.bridges)
    return count * (1 + 2 * (4 + 2 * n_sub + 2))


def table_width(case: Case, n_structure: int) -> int:
    """Columns a row of the A_ss0⁻¹ table keeps, at most: twice the DOFs a train length spans where they are
    densest (the rail over a deck), on either side of the row's DOF.  The rows are cut where they have decayed,
    within metres at the time steps the rules give (tests/solver/solve/test_inverse_table.py), so this bounds
    the table from above (Example 1's default model: 400–650 columns on average, bounded by its 3818)."""
    l, l_r = case.mesh.element_length, rail_element_length(case)
    density = 2 / l + (2 / l_r if case.track else 0.0)  # DOF per metre
    reach = math.ceil(case.consist().length * density) + 8
    return min(n_structure, 4 * reach + 1)


def size_of_case(case: Case, speeds: list[float]) -> CaseSize:
    """:class:`CaseSize` of a one-train case at ``speeds`` [m/s] (an upper bound: supports fix a few DOF)."""
    l, l_r = case.mesh.element_length, rail_element_length(case)
    bridge_nodes = sum(_nodes(span, l) for bridge in case.bridges for span in bridge.spans)
    rail_nodes = _nodes(case.model_length, l_r) + sum(continuation(case)) if case.track else 0
    n_structure = 2 * (bridge_nodes + rail_nodes)
    consist = case.consist()
    with_dof = [m for m in consist.models if m != "moving_force"]
    n_wheels = len(consist.axle_positions) + WHEELS_PER_VEHICLE * len(consist.vehicles)
    n_running = 2 * (rail_nodes or bridge_nodes)
    n_dof = n_structure + (VEHICLE_DOF + WHEELS_PER_VEHICLE * case.hertz) * len(with_dof)
    steps = [time_grid(case, v).n_total + time_grid(case, v).n_pre for v in speeds]
    table = n_running * table_width(case, n_structure) if with_dof else 0
    kept = n_dof if not case.hertz else min(n_dof, n_dof - n_structure + _monitor_dofs(case))
    memory = [DOUBLE * (3.0 * (n + 1) * kept + table) for n in steps]
    static = DOUBLE * STATIC_COPIES * n_structure * static_positions(case)[1]
    return CaseSize(n_structure, n_dof - n_structure, n_wheels, n_running, static, steps, memory)


def memory_problem(case: Case, size: CaseSize, limit: float, limit_name: str) -> tuple[tuple[str, ...], str] | None:
    """The field of ``case`` to change and why, where the most memory one step of its work needs
    (:attr:`CaseSize.peak_memory` of ``size``) is above ``limit`` [bytes], named ``limit_name``; else None."""
    if size.peak_memory <= limit:
        return None
    need = f"needs about {size.peak_memory / 1e9:.3g} GB, above the limit of {limit / 1e9:.3g} GB ({limit_name})"
    if size.static_memory >= max(size.memory):
        return ("mesh", "element_length"), (
            f"the job needs too much memory: its static reference ({size.n_structure} structure DOF at every train "
            f"position l/10 apart) {need}; use a longer mesh.element_length")
    analysis = case.analysis
    by_dt_max = analysis.dt_max and case_steps(case, analysis.speeds.start) > analysis.time_steps
    field, fewer = (("analysis", "dt_max"), "a longer analysis.dt_max") if by_dt_max else (
        ("analysis", "time_steps"), "fewer analysis.time_steps")
    return field, (f"the job needs too much memory: one speed ({size.n_dof} DOF × {max(size.steps)} time steps) "
                   f"{need}; use {fewer} or a longer mesh.element_length")
