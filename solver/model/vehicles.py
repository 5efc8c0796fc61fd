"""Vehicle matrices (paper eqs. 9–11, Figs. 2 and 5) and the wheel table.

Full vehicle (``full``), DOF ``[y_c, θ_c, y_t1, θ_t1, y_t2, θ_t2]`` (m, rad):
car body (m_c, J_c), rear bogie t1 at L1 behind the car-body CG, front bogie
t2 at L2 ahead (m_t, J_t each).  The car-body point above the rear bogie moves
y_c − L1·θ_c, above the front one y_c + L2·θ_c; a bogie's rear wheel point
y_t − L_t·θ_t, its front one y_t + L_t·θ_t.  M_vj = diag(m_c, J_c, m_t, J_t,
m_t, J_t) and K_vj as eq. 11 with K44 = K66 = 2k_p·L_t² (the seed misprints
L1²); C_vj is K_vj with every k replaced by c.

Half vehicles (``half``), DOF ``[y_c1, y_t1, θ_t1, y_c2, y_t2, θ_t2]``: two
two-wheelset half vehicles on the whole vehicle's bogies, car-body masses
m_c·L2/(L1+L2) over the rear bogie and m_c·L1/(L1+L2) over the front one, no
car-body pitch.

Moving forces (``moving_force``): no vehicle DOF.

Hertz contact (``contact.model`` hertz): each of the four wheelsets has its own DOF y_w (m, downward),
appended to the vehicle's six: [.., y_w1, y_w2, y_w3, y_w4] in the wheels' order, with mass m_w and
the primary suspension k_p, c_p between y_w and its point on the bogie, y_t ± L_t·θ_t.  The 6 × 6 part
is the same (it already holds the primary springs' 2k_p and 2k_p·L_t² on the bogies); the wheelset rows add
k_p on y_w and −k_p, ∓k_p L_t between y_w and (y_t, θ_t).  DOFs are measured from the static equilibrium on
a rigid rail (each wheel compressed by δ0 under P_h/2), so the wheelset's equation carries P_h − R_h.

Wheels, four per vehicle, in the paper's order h = 1..4 (rear bogie rear and
front wheel, front bogie rear and front wheel).  Vehicle 0 leads; the leading
axle is at offset 0 and every other axle at a negative offset behind it.
Static wheel load (eq. 28): P_h = (m_w + m_t/2 + m_c/2 · L2/(L1+L2)) g on the
rear bogie's wheels, L1 in place of L2 on the front bogie's.

A train may mix vehicles (a consist, :mod:`solver.model.trains`): every vehicle has
its own 6 × 6 blocks and its own wheels, and ``wheel_block`` names, per wheel,
the vehicle block it hangs from.  Vehicles with DOFs (full, half) have six
each, numbered in running order; a moving-force vehicle, or the bare axle
forces of a load model (HSLM-A), has none (block −1, bogie DOFs −1,
m_w = k_p = c_p = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.case import Case
from solver.case.size import hertz_constant, static_wheel_loads
from solver.model.trains import CarSpec, train_layout


@dataclass
class VehicleSet:
    """All vehicles of a train: per-vehicle 6×6 blocks, the block-diagonal M_vv, C_vv, K_vv (dense,
    n_dof²) they make, and per-wheel arrays."""

    n_dof: int
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    blocks_M: np.ndarray  # (n_blocks, 6, 6): the diagonal blocks of M, one per vehicle with DOFs
    blocks_C: np.ndarray
    blocks_K: np.ndarray
    offset: np.ndarray  # (W,) m behind the leading axle (≤ 0)
    load: np.ndarray  # (W,) static wheel load P_h [N]
    m_w: np.ndarray  # (W,) kg
    k_p: np.ndarray  # (W,) N/m
    c_p: np.ndarray  # (W,) N s/m
    bogie_y: np.ndarray  # (W,) vehicle DOF of the bogie deflection, −1 without vehicle DOFs
    bogie_theta: np.ndarray  # (W,) vehicle DOF of the bogie pitch
    arm: np.ndarray  # (W,) ∓L_t: the wheel's point on the bogie moves y_t + arm·θ_t [m]
    wheel_vehicle: np.ndarray  # (W,) vehicle of the consist the wheel belongs to, −1 for bare axle forces
    wheel_block: np.ndarray  # (W,) block (block_size DOFs from block_size·block) the wheel hangs from, −1 none
    wheelset: np.ndarray  # (W,) vehicle DOF of the wheelset (Hertz contact), −1 where the wheel follows the rail
    cars: tuple[CarSpec, ...]  # the vehicles in running order
    vehicle_dof: np.ndarray  # (n_vehicles,) first vehicle DOF of each vehicle, −1 without DOFs
    model: str  # the vehicles' model, "mixed" when they differ ("moving_force" for bare axle forces)
    block_size: int = 6  # DOFs per vehicle: 6, or 10 with the wheelsets of Hertz contact
    hertz_G: np.ndarray | None = None  # (W,) G of each wheel's Hertz springs [m/N^⅔] (Hertz contact)

    @property
    def delta0(self) -> np.ndarray:
        """(W,) static compression δ0 = G (P_h/2)^⅔ of each wheel of a wheelset [m] (Hertz contact)."""
        assert self.hertz_G is not None, "Hertz contact only"
        return self.hertz_G * (self.load / 2) ** (2 / 3)

    @property
    def n_wheels(self) -> int:
        return self.offset.size

    @property
    def n_vehicles(self) -> int:
        return len(self.cars)

    def point_weights(self, vehicle: int, point: str) -> np.ndarray:
        """Weights over the vehicle DOFs of a car-body point (``cg``, ``rear_bogie``, ``front_bogie``)."""
        j = vehicle % self.n_vehicles
        car, base = self.cars[j], int(self.vehicle_dof[j])
        if base < 0:
            raise ValueError(f"vehicle {vehicle} is a moving force: it has no car body")
        w = np.zeros(self.n_dof)
        L1, L2 = car.L1, car.L2
        if car.model == "full":
            w[base] = 1.0
            w[base + 1] = {"cg": 0.0, "rear_bogie": -L1, "front_bogie": L2}[point]
        else:  # half: y_c1 at base, y_c2 at base + 3
            rear, front = {"cg": (L2 / (L1 + L2), L1 / (L1 + L2)), "rear_bogie": (1.0, 0.0),
                           "front_bogie": (0.0, 1.0)}[point]
            w[base], w[base + 3] = rear, front
        return w


def _suspension_block(ks: float, kp: float, L1: float, L2: float, Lt: float) -> np.ndarray:
    """K_vj of eq. 11 (or C_vj with c in place of k), DOF [y_c, θ_c, y_t1, θ_t1, y_t2, θ_t2]."""
    K = np.zeros((6, 6))
    K[0, 0] = 2 * ks
    K[0, 1] = ks * (L2 - L1)
    K[0, 2] = K[0, 4] = -ks
    K[1, 1] = ks * (L1 * L1 + L2 * L2)
    K[1, 2] = ks * L1
    K[1, 4] = -ks * L2
    K[2, 2] = K[4, 4] = ks + 2 * kp
    K[3, 3] = K[5, 5] = 2 * kp * Lt * Lt
    return np.triu(K) + np.triu(K, 1).T


def _half_block(ks: float, kp: float, Lt: float) -> np.ndarray:
    """One half vehicle, DOF [y_c, y_t, θ_t]."""
    return np.array([[ks, -ks, 0.0], [-ks, ks + 2 * kp, 0.0], [0.0, 0.0, 2 * kp * Lt * Lt]])


def with_wheelsets(Mj: np.ndarray, Cj: np.ndarray, Kj: np.ndarray, car: CarSpec, bogie_dofs: tuple[int, ...]):
    """The 6 × 6 blocks grown to 10 × 10 by the four wheelset DOFs (module docstring)."""
    out = []
    for X, spring, mass in ((Mj, 0.0, car.m_w), (Cj, car.c_p, 0.0), (Kj, car.k_p, 0.0)):
        Y = np.zeros((10, 10))
        Y[:6, :6] = X
        for w, (y, th, arm) in enumerate(_wheel_points(bogie_dofs, car.Lt)):
            b = np.zeros(10)
            b[6 + w], b[y], b[th] = 1.0, -1.0, -arm
            Y += spring * np.outer(b, b)
            Y[6 + w, 6 + w] += mass
        Y[:6, :6] = X  # the bogie rows of the primary springs are in the 6 × 6 block already
        out.append(Y)
    return tuple(out)


def _wheel_points(bogie_dofs: tuple[int, ...], Lt: float) -> list[tuple[int, int, float]]:
    """(bogie y DOF, bogie θ DOF, arm) of the four wheels in order: rear bogie rear, front; front bogie rear,
    front."""
    rear_y, rear_th, front_y, front_th = bogie_dofs
    return [(y, th, sign * Lt) for y, th in ((rear_y, rear_th), (front_y, front_th)) for sign in (-1.0, 1.0)]


def vehicle_blocks(car: CarSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M_vj, C_vj, K_vj) of one full or half vehicle (6 × 6 each)."""
    L1, L2, Lt = car.L1, car.L2, car.Lt
    ks, cs, kp, cp = car.k_s, car.c_s, car.k_p, car.c_p
    if car.model == "full":
        Mj = np.diag([car.m_c, car.J_c, car.m_t, car.J_t, car.m_t, car.J_t])
        return Mj, _suspension_block(cs, cp, L1, L2, Lt), _suspension_block(ks, kp, L1, L2, Lt)
    m_rear, m_front = car.m_c * L2 / (L1 + L2), car.m_c * L1 / (L1 + L2)
    Mj = np.diag([m_rear, car.m_t, car.J_t, m_front, car.m_t, car.J_t])
    Kj, Cj = np.zeros((6, 6)), np.zeros((6, 6))
    for s in (slice(0, 3), slice(3, 6)):
        Kj[s, s], Cj[s, s] = _half_block(ks, kp, Lt), _half_block(cs, cp, Lt)
    return Mj, Cj, Kj


def _bogie_dofs(car: CarSpec) -> tuple[int, int, int, int]:
    """(rear y, rear θ, front y, front θ): the bogie DOFs inside a vehicle block."""
    return (2, 3, 4, 5) if car.model == "full" else (1, 2, 4, 5)


def build_vehicles(case: Case) -> VehicleSet:
    layout = train_layout(case)
    cars = layout.cars
    hertz = case.hertz
    nb = 10 if hertz else 6
    blocks = [with_wheelsets(*vehicle_blocks(car), car, _bogie_dofs(car)) if hertz else vehicle_blocks(car)
              for car in cars if car.has_dof]
    n_dof = nb * len(blocks)
    M, C, K = (np.zeros((n_dof, n_dof)) for _ in range(3))
    for b, (Mj, Cj, Kj) in enumerate(blocks):
        s = slice(nb * b, nb * b + nb)
        M[s, s], C[s, s], K[s, s] = Mj, Cj, Kj
    blocks_M, blocks_C, blocks_K = (np.array([blk[i] for blk in blocks]).reshape(-1, nb, nb) for i in range(3))
    columns: dict[str, list[float]] = {key: [] for key in (
        "offset", "load", "m_w", "k_p", "c_p", "bogie_y", "bogie_theta", "arm", "wheel_vehicle", "wheel_block",
        "wheelset")}
    vehicle_dof, block = [], 0
    for j, car in enumerate(cars):
        L1, L2, Lt, mc, mt, mw = car.L1, car.L2, car.Lt, car.m_c, car.m_t, car.m_w
        rear_y, rear_th, front_y, front_th = _bogie_dofs(car)
        base = nb * block if car.has_dof else -1
        vehicle_dof.append(base)
        P_rear, P_front = static_wheel_loads(mw, mt, mc, L1, L2)
        front_centre = car.front
        rear_centre = front_centre - L2 - L1
        wheel = 0
        for centre, P, y, th in ((rear_centre, P_rear, rear_y, rear_th), (front_centre, P_front, front_y, front_th)):
            for sign in (-1.0, 1.0):
                for key, value in (("offset", centre + sign * Lt), ("load", P), ("arm", sign * Lt),
                                   ("m_w", mw if car.has_dof else 0.0), ("k_p", car.k_p), ("c_p", car.c_p),
                                   ("bogie_y", base + y if car.has_dof else -1),
                                   ("bogie_theta", base + th if car.has_dof else -1),
                                   ("wheel_vehicle", j), ("wheel_block", block if car.has_dof else -1),
                                   ("wheelset", base + 6 + wheel if car.has_dof and hertz else -1)):
                    columns[key].append(value)
                wheel += 1
        block += car.has_dof
    for x, P in zip(layout.force_offsets, layout.force_loads):  # bare axle forces (HSLM-A)
        for key, value in (("offset", x), ("load", P), ("arm", 0.0), ("m_w", 0.0), ("k_p", 0.0), ("c_p", 0.0),
                           ("bogie_y", -1), ("bogie_theta", -1), ("wheel_vehicle", -1), ("wheel_block", -1),
                           ("wheelset", -1)):
            columns[key].append(value)
    ints = ("bogie_y", "bogie_theta", "wheel_vehicle", "wheel_block", "wheelset")
    arrays = {key: np.array(values, dtype=np.int64 if key in ints else float) for key, values in columns.items()}
    models = {car.model for car in cars} or {"moving_force"}
    return VehicleSet(
        n_dof=n_dof, M=M, C=C, K=K, blocks_M=blocks_M, blocks_C=blocks_C, blocks_K=blocks_K, **arrays,
        cars=cars, vehicle_dof=np.array(vehicle_dof, dtype=np.int64),
        model=models.pop() if len(models) == 1 else "mixed", block_size=nb,
        hertz_G=np.full(len(arrays["load"]), hertz_constant(case.wheel_radius)) if hertz else None,
    )
