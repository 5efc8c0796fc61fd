"""The speed-independent finite-element model of a case.

Structure DOFs (rail and bridge nodes, two per node: deflection w [m] and
rotation θ [rad]) are numbered by station along x — rail node, then the
bridge node(s) below it — so the structural matrices are banded.  Constrained
DOFs (pinned rail ends, every pier and abutment) are left out; index −1 in a
DOF table means "fixed at zero".

Rail elements have their own length l_r (:func:`solver.case.size.rail_element_length`, l under the paper
preset), n = l/l_r of them over each deck element; a rail element over a deck element couples to it through
the bed by −k_rb ∫ N_rᵀ N_b dx over the rail element (4-point Gauss, exact for the cubic × cubic).  Outside
the paper preset the rail continues on its bed (over rigid ground) before x = 0 and after the modelled
track (:func:`solver.case.size.continuation`), so the running surface starts at ``running_start`` < 0.

Each beam element is a :class:`BeamElement` record that states the rows it
adds to the global matrices, including the rail bed between rail and deck
(K_rr3, C_rr2 on the rail, K_bi2, C_bi2 on the deck, and −k_rb ∫NᵀN in the
coupling blocks K_rb = K_brᵀ of eq. 25).  The same records assemble the
global K, C, M and recover the element end forces (bending moments).

Vehicle DOFs (six per vehicle, eq. 3) follow, with the per-vehicle matrices
M_vj, K_vj, C_vj of eqs. 9–11 (see :mod:`solver.model.vehicles`).  Wheels are
described by per-wheel arrays (offset behind the leading axle, static load
P_h, m_w, k_p, c_p, L_t and the bogie DOFs they hang from).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from solver.case import BridgeMonitor, Case, RailMonitor, VehicleMonitor, element_count
from solver.case.schema import RailBed
from solver.case.size import BETA_L_MAX, continuation, passage_length, rail_beta, running_element_length
from solver.model.elements import beam_stiffness, consistent_mass, hermite
from solver.model.irregularity import Irregularity, build_irregularity, smooth
from solver.model.modes import DENSE_EIGEN_LIMIT, natural_frequencies, rayleigh_coefficients
from solver.model.trains import train_layout
from solver.model.vehicles import VehicleSet, build_vehicles

if TYPE_CHECKING:
    import scipy.sparse as sp

#: Number of natural frequencies reported per bridge.
REPORTED_MODES = 8


@dataclass
class BeamElement:
    """Rows one beam element adds to the global matrices.

    ``own`` are its four DOFs [w1, θ1, w2, θ2]; ``partner`` the four DOFs of
    the beam on the other side of the rail bed (bridge under a rail element,
    rail over a bridge element), or None.  Its end forces are
    ``f = K_own u_own + K_partner u_partner + (C…) u̇ + M_own ü − f_wheels``.
    """

    own: np.ndarray
    partner: np.ndarray | None
    K_own: np.ndarray
    C_own: np.ndarray
    M_own: np.ndarray
    K_partner: np.ndarray | None
    C_partner: np.ndarray | None
    beam: int  # 0 the rail, i + 1 bridge i
    running: int  # index of this element on the running surface, or −1


@dataclass
class BridgeModes:
    bridge: int
    omega: np.ndarray  # rad/s


@dataclass
class Model:
    case: Case
    l: float  # deck element length [m]
    n_structure: int
    n_vehicle: int
    elements: list[BeamElement]
    running_dofs: np.ndarray  # (n_running_elements, 4) structure DOFs of the running surface, −1 fixed
    running_length: float  # m
    vehicles: VehicleSet
    modes: list[BridgeModes]
    monitors: list[MonitorPoint]
    passage_length: float  # m: leading axle from x = 0 until the trailing axle leaves
    warnings: list[str] = field(default_factory=list)
    irregularity: Irregularity = smooth  # r(x) of the running surface (the case's ``irregularity``)
    l_run: float = 0.0  # length of the running elements (the rail's l_r, or the decks' l) [m]
    running_start: float = 0.0  # x of the running surface's first node (< 0 where the rail continues) [m]

    def recorded_dofs(self) -> np.ndarray:
        """The DOFs the results read where the contact forces come from the solution path: the monitors' nodes
        and elements (deck and rail) and every vehicle DOF."""
        dofs = [np.arange(self.n_structure, self.n_dof)]
        for point in self.monitors:
            dofs.append(np.array([point.w_dof]))
            for el, _, _ in point.sides:
                dofs += [el.own] + ([el.partner] if el.partner is not None else [])
        out = np.unique(np.concatenate(dofs))
        return out[out >= 0]

    @property
    def running_offset(self) -> np.ndarray:
        """The wheels' offsets measured in the running surface's own x (from its first node) [m]."""
        return self.vehicles.offset - self.running_start

    @property
    def K_s(self) -> sp.csr_matrix:
        """Stiffness of the structure (rail, bed, decks) [N/m], assembled on first use (the modal path never
        uses it)."""
        return self.cached("K_s", lambda: _assemble(self.elements, self.n_structure, "K"))

    @property
    def C_s(self) -> sp.csr_matrix:
        """Damping of the structure [N s/m] (eq. 20 and the bed), assembled on first use."""
        return self.cached("C_s", lambda: _assemble(self.elements, self.n_structure, "C"))

    @property
    def M_s(self) -> sp.csr_matrix:
        """Mass of the structure [kg], assembled on first use."""
        return self.cached("M_s", lambda: _assemble(self.elements, self.n_structure, "M"))

    @property
    def n_dof(self) -> int:
        return self.n_structure + self.n_vehicle

    @property
    def has_track(self) -> bool:
        return self.case.track is not None

    def cached(self, key: str, compute):
        """A derived, speed-independent quantity, computed once per model."""
        store = self.__dict__.setdefault("_cache", {})
        if key not in store:
            store[key] = compute()
        return store[key]


@dataclass
class MonitorPoint:
    """A monitored quantity set: displacement, acceleration and (on beams) bending moment.

    On a beam: ``w_dof`` is the structure DOF of the node's deflection (−1 at a
    support); the moment is the mean over ``sides`` of ``sign · f_e[row]``.
    On a vehicle: ``vehicle_weights`` combine vehicle DOFs into the car-body point.
    """

    name: str
    on: str
    x: float | None = None
    bridge: int | None = None
    vehicle: int | None = None
    point: str | None = None
    w_dof: int = -1
    sides: list[tuple[BeamElement, int, float]] = field(default_factory=list)
    vehicle_weights: np.ndarray | None = None


class _Numbering:
    """Free-DOF numbering by station along x (rail first, then bridges)."""

    def __init__(self):
        self.keys: list[tuple] = []

    def add(self, x: float, beam: int, node: int, dof: int, fixed: bool):
        if not fixed:
            self.keys.append((round(x, 9), beam, node, dof))

    def finish(self) -> dict[tuple, int]:
        order = sorted(self.keys)
        return {(beam, node, dof): i for i, (_, beam, node, dof) in enumerate(order)}


def build_model(case: Case) -> Model:
    """Assemble every speed-independent part of the case's FE model."""
    l = case.mesh.element_length
    l_r = running_element_length(case)
    n_sub = round(l / l_r) if case.track else 1  # rail elements per deck element
    track = case.track
    before, after = continuation(case)
    n_left = element_count(track.left_approach, l) if track else 0
    n_bridge_el = [sum(element_count(s, l) for s in b.spans) for b in case.bridges]
    n_model_el = n_left + sum(n_bridge_el) + (element_count(track.right_approach, l) if track else 0)
    n_rail_el = before + n_model_el * n_sub + after

    numbering = _Numbering()
    # beam 0 is the rail, beam i + 1 is bridge i; stations in units of l_r from the running surface's start
    if track:
        pinned = track.rail_ends == "pinned"
        for node in range(n_rail_el + 1):
            end = node in (0, n_rail_el)
            numbering.add(node, 0, node, 0, fixed=pinned and end)
            numbering.add(node, 0, node, 1, fixed=False)
    bridge_first_el = np.cumsum([n_left] + n_bridge_el)[:-1]
    supports = [_support_nodes(b, l) for b in case.bridges]
    for i, n_el in enumerate(n_bridge_el):
        for node in range(n_el + 1):
            x = before + (bridge_first_el[i] + node) * n_sub if track else (bridge_first_el[i] + node) * l
            numbering.add(x, i + 1, node, 0, fixed=node in supports[i])
            numbering.add(x, i + 1, node, 1, fixed=False)
    index = numbering.finish()
    n_s = len(index)

    def dofs(beam: int, e: int) -> np.ndarray:
        return np.array([index.get((beam, e, 0), -1), index.get((beam, e, 1), -1),
                         index.get((beam, e + 1, 0), -1), index.get((beam, e + 1, 1), -1)], dtype=np.int64)

    warnings: list[str] = []
    modes: list[BridgeModes] = []
    elements: list[BeamElement] = []
    bed = track.bed if track else RailBed(stiffness=0.0, damping=0.0)
    B_k = consistent_mass(bed.stiffness, l)  # the rail bed (zero without track)
    B_c = consistent_mass(bed.damping, l)
    # ∫ N_bᵀ N_r over each of the n_sub rail elements on a deck element (the bed's coupling), rows deck DOFs
    coupling = _bed_coupling(l, n_sub) if track and n_sub > 1 else None

    # bridges: bare K1, M for the eigen-solution, then Rayleigh C1 (eq. 20)
    bridge_el_dofs: list[list[np.ndarray]] = []
    for i, bridge in enumerate(case.bridges):
        Ke, Me = beam_stiffness(bridge.E * bridge.I, l), consistent_mass(bridge.mass_per_length, l)
        el_dofs = [dofs(i + 1, e) for e in range(n_bridge_el[i])]
        bridge_el_dofs.append(el_dofs)
        omega = _bare_frequencies(el_dofs, Ke, Me, REPORTED_MODES)
        modes.append(BridgeModes(i, omega))
        alpha, beta = rayleigh_coefficients(bridge.damping_ratio, omega)
        for e, d in enumerate(el_dofs):
            rail_e = bridge_first_el[i] + e
            partner, K_p, C_p = None, None, None
            if track and coupling is None:
                partner, K_p, C_p = dofs(0, rail_e), -B_k, -B_c
            elif track and coupling is not None:
                partner, T = _rail_partner(dofs, before + rail_e * n_sub, n_sub, coupling)
                K_p, C_p = -bed.stiffness * T, -bed.damping * T
            elements.append(BeamElement(
                own=d, partner=partner,
                K_own=Ke + (B_k if track else 0.0), C_own=alpha * Me + beta * Ke + (B_c if track else 0.0), M_own=Me,
                K_partner=K_p, C_partner=C_p,
                beam=i + 1, running=-1 if track else rail_e,
            ))

    if track:
        rail = track.rail
        Ke, Me = beam_stiffness(rail.E * rail.I, l_r), consistent_mass(rail.mass_per_length, l_r)
        R_k, R_c = (consistent_mass(bed.stiffness, l_r), consistent_mass(bed.damping, l_r)) if coupling is not None \
            else (B_k, B_c)
        rail_dofs = [dofs(0, e) for e in range(n_rail_el)]
        # ζ_r (eq. 20 for the rail): ω1, ω2 of the rail on its bed over rigid ground; C = αM_r + βK_r1
        alpha, beta = rayleigh_coefficients(rail.damping_ratio, _bare_frequencies(rail_dofs, Ke + R_k, Me, 4)) \
            if rail.damping_ratio > 0 else (0.0, 0.0)
        under = {}
        for i, el_dofs in enumerate(bridge_el_dofs):
            for e, d in enumerate(el_dofs):
                under[bridge_first_el[i] + e] = d
        for e, d in enumerate(rail_dofs):
            deck_e, sub = divmod(e - before, n_sub)
            partner = under.get(deck_e) if e >= before else None
            K_p = C_p = None
            if partner is not None:
                K_p, C_p = (-B_k, -B_c) if coupling is None else \
                    (-bed.stiffness * coupling[sub].T, -bed.damping * coupling[sub].T)
            elements.append(BeamElement(
                own=d, partner=partner,
                K_own=Ke + R_k, C_own=alpha * Me + beta * Ke + R_c, M_own=Me,
                K_partner=K_p, C_partner=C_p,
                beam=0, running=e,
            ))
        warnings += _rail_mesh_warnings(case, l_r)

    running = sorted((el for el in elements if el.running >= 0), key=lambda el: el.running)
    running_dofs = np.array([el.own for el in running], dtype=np.int64).reshape(-1, 4)
    vehicles = build_vehicles(case)
    model = Model(
        case=case, l=l, n_structure=n_s, n_vehicle=vehicles.n_dof,
        elements=elements,
        running_dofs=running_dofs, running_length=len(running) * (l_r if track else l),
        vehicles=vehicles, modes=modes, monitors=[],
        passage_length=passage_length(case), warnings=warnings,
        irregularity=build_irregularity(case.irregularity, case.model_length),
        l_run=l_r if track else l, running_start=-before * l_r,
    )
    model.monitors = _monitor_points(model, index, before, n_sub, bridge_first_el)
    return model


def _bed_coupling(l: float, n_sub: int) -> np.ndarray:
    """(n_sub, 4, 4): ∫ N_b(x)ᵀ N_r(x − s·l_r) dx over rail element s of a deck element of length l
    (rows the deck element's DOFs, columns the rail element's), by 4-point Gauss–Legendre (exact)."""
    l_r = l / n_sub
    points, weights = np.polynomial.legendre.leggauss(4)
    out = np.zeros((n_sub, 4, 4))
    Nb, Nr = np.zeros((3, 4)), np.zeros((3, 4))
    for s in range(n_sub):
        for p, w in zip(points, weights):
            xi = (p + 1) * l_r / 2
            hermite(s * l_r + xi, l, Nb)
            hermite(xi, l_r, Nr)
            out[s] += w * l_r / 2 * np.outer(Nb[0], Nr[0])
    return out


def _rail_partner(dofs, first_rail_el: int, n_sub: int, coupling: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rail DOFs over one deck element (its ``n_sub`` rail elements from ``first_rail_el``) and the
    (4, m) coupling ∫ N_bᵀ N_r gathered onto them."""
    rail = [dofs(0, first_rail_el + s) for s in range(n_sub)]
    partner = np.unique(np.concatenate(rail))
    partner = partner[partner >= 0]
    where = {g: k for k, g in enumerate(partner)}
    T = np.zeros((4, partner.size))
    for s, d in enumerate(rail):
        for q in range(4):
            if d[q] >= 0:
                T[:, where[d[q]]] += coupling[s][:, q]
    return partner, T


def _rail_mesh_warnings(case: Case, l_r: float) -> list[str]:
    """Where the rail mesh is coarse for the rail on its bed: what is coarse and what to change."""
    beta = rail_beta(case)
    if beta == 0:
        return []
    if case.paper:
        if l_r > 0.5 / beta:
            return [f"rail element length {l_r} m exceeds 0.5/β_r = {0.5 / beta:.3g} m "
                    f"(β_r = (k_rb/(4 E_r I_r))^¼ = {beta:.4g} 1/m): rail moments under a wheel are coarse"]
        return []
    if beta * l_r > BETA_L_MAX * (1 + 1e-9):
        n = int(np.ceil(beta * case.mesh.element_length / BETA_L_MAX - 1e-9))
        return [f"the rail elements of {l_r:.4g} m give β_r·l_r = {beta * l_r:.3g} > {BETA_L_MAX} (β_r = "
                f"{beta:.4g} 1/m): the rail's deflection and moment under a wheel, and so the contact forces, "
                f"vary by more than 0.5 % from element to element; set mesh.rail_element_length to "
                f"element_length/{n} = {case.mesh.element_length / n:.4g} m or less (or leave it out)"]
    return []


def _support_nodes(bridge, l: float) -> set[int]:
    nodes, at = {0}, 0
    for span in bridge.spans:
        at += element_count(span, l)
        nodes.add(at)
    return nodes


def _triplets(elements: list[BeamElement], kind: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, columns, values) of the global matrix ``kind`` (K, C or M) from the element rows, fixed DOFs
    dropped (repeated entries add up)."""
    rows, cols, vals = [], [], []
    for el in elements:
        blocks: list[tuple[Any, Any]] = [(el.own, getattr(el, f"{kind}_own"))]
        partner = getattr(el, f"{kind}_partner", None) if kind != "M" else None
        if partner is not None:
            blocks.append((el.partner, partner))
        for col_dofs, block in blocks:
            r, c = np.meshgrid(el.own, col_dofs, indexing="ij")
            keep = (r >= 0) & (c >= 0)
            rows.append(r[keep])
            cols.append(c[keep])
            vals.append(block[keep])
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)


def _assemble(elements: list[BeamElement], n: int, kind: str) -> sp.csr_matrix:
    """The global matrix ``kind`` (K, C or M), sparse."""
    import scipy.sparse as sp  # here, not at import: the modal path needs no sparse matrices

    rows, cols, vals = _triplets(elements, kind)
    return sp.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()


def _bare_frequencies(el_dofs: list[np.ndarray], Ke: np.ndarray, Me: np.ndarray, count: int) -> np.ndarray:
    """ω (rad/s) of the beam made of ``el_dofs`` alone, with element stiffness ``Ke`` and mass ``Me``
    (dense matrices up to DENSE_EIGEN_LIMIT DOFs)."""
    used = np.unique(np.concatenate(el_dofs))
    used = used[used >= 0]
    local = {g: i for i, g in enumerate(used)}
    bare = [BeamElement(np.array([local.get(g, -1) for g in d]), None, Ke, Ke, Me, None, None, -1, -1) for d in el_dofs]
    n = len(used)
    if n > DENSE_EIGEN_LIMIT:
        return natural_frequencies(_assemble(bare, n, "K"), _assemble(bare, n, "M"), count)
    K, M = np.zeros((n, n)), np.zeros((n, n))
    for X, kind in ((K, "K"), (M, "M")):
        rows, cols, vals = _triplets(bare, kind)
        np.add.at(X, (rows, cols), vals)
    return natural_frequencies(K, M, count)


def _monitor_points(model: Model, index, before: int, n_sub: int, bridge_first_el) -> list[MonitorPoint]:
    case, l = model.case, model.l
    specs = monitor_specs(case)
    by_beam: dict[int, list[BeamElement]] = {}
    for el in model.elements:
        by_beam.setdefault(el.beam, []).append(el)
    points = []
    for spec in specs:
        if isinstance(spec, VehicleMonitor):
            points.append(MonitorPoint(spec.name, "vehicle", vehicle=spec.vehicle, point=spec.point,
                                       vehicle_weights=model.vehicles.point_weights(spec.vehicle, spec.point)))
            continue
        if isinstance(spec, RailMonitor):
            beam, node = 0, before + element_count(spec.x, l) * n_sub
            bridge = None
        else:
            bridge = case.locate(spec.x, spec.bridge).bridge
            beam, node = bridge + 1, element_count(spec.x, l) - bridge_first_el[bridge]
        elems = by_beam[beam]
        sides = []
        if node > 0:
            sides.append((elems[node - 1], 3, -1.0))  # right end of the element on the left
        if node < len(elems):
            sides.append((elems[node], 1, +1.0))  # left end of the element on the right
        points.append(MonitorPoint(spec.name, spec.on, x=spec.x, bridge=bridge,
                                   w_dof=index.get((beam, node, 0), -1), sides=sides))
    return points


def monitor_specs(case: Case) -> list:
    """The monitors of a case: its own, or :func:`default_monitors` where it names none."""
    return list(case.monitors) if case.monitors else default_monitors(case)


def default_monitors(case: Case) -> list:
    """Midpoint of every span of every bridge, the rail above it, and the leading and trailing car bodies' CG
    (where those vehicles have a car body)."""
    l = case.mesh.element_length
    out: list = []
    start = case.bridge_start
    for i, bridge in enumerate(case.bridges):
        at = start
        for j, span in enumerate(bridge.spans):
            mid = at + l * round(span / l / 2)  # nearest node to midspan
            out.append(BridgeMonitor(name=f"bridge_b{i}_s{j}", on="bridge", x=mid, bridge=i))
            if case.track:
                out.append(RailMonitor(name=f"rail_b{i}_s{j}", on="rail", x=mid))
            at += span
        start += bridge.length
    cars = train_layout(case).cars
    if cars and cars[0].has_dof:
        out.append(VehicleMonitor(name="car_first_cg", on="vehicle", vehicle=0, point="cg"))
    if cars and cars[-1].has_dof:
        out.append(VehicleMonitor(name="car_last_cg", on="vehicle", vehicle=-1, point="cg"))
    return out
