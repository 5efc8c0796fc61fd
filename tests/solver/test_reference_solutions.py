"""The FE solver against independent reference solutions (``tests/reference/``, which never imports solver).

* Constant moving forces on a simply supported beam against Frýba's closed-form series solution,
  undamped and damped: one force crossing alone, and a vehicle's four axle loads (the series superposed
  over the axles) over the whole passage and a free-vibration tail.
* Vehicles crossing a simply supported beam without track against a modal-superposition solution with
  its own Newmark integrator: the paper's verification case (5 four-wheelset vehicles, 101 speeds) and a
  single sprung mass.
* The resonance peaks of the verification case (docs/paper-examples.md) and its convergence in mesh and
  time step.

The 101-speed FE sweep of the verification case and its modal counterpart are computed once per module.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import case_dict
from reference import fryba, modal_vbi

from solver import build_model, parse_case, run_sweep, solve_history, static_reference

VERIFICATION = "lou2007-verification"
MONITOR = "bridge_mid"  # x = 16 m, the midspan of the 32 m bridge
SPAN = 32.0


def _bridge(d: dict) -> tuple[float, float, float]:
    b = d["bridges"][0]
    assert b["spans"] == [SPAN]
    return b["E"] * b["I"], b["mass_per_length"], b["damping_ratio"]


def _modal_beam(d: dict, n_modes: int) -> modal_vbi.SimpleBeam:
    EI, m, zeta = _bridge(d)
    return modal_vbi.SimpleBeam(SPAN, EI, m, zeta, n_modes)


def _modal_full_train(d: dict) -> modal_vbi.TrainMatrices:
    v, g = d["vehicle"], d["vehicle"]["geometry"]
    return modal_vbi.full_vehicles(
        d["train"]["n_vehicles"], v["car_body"]["mass"], v["car_body"]["pitch_inertia"], v["bogie"]["mass"],
        v["bogie"]["pitch_inertia"], v["wheelset"]["mass"], v["primary"]["stiffness"], v["primary"]["damping"],
        v["secondary"]["stiffness"], v["secondary"]["damping"], g["L1"], g["L2"], g["Lt"], d["train"]["Ld"])


# --- 1. a constant moving force: Frýba's series solution ----------------------------------------------

def test_series_solution_is_fryba_formula_and_solves_the_modal_equation():
    """The reference itself, for one force: the per-mode closed form equals Frýba's eq. (1.30) written out
    literally (one damping rate for all modes), and each mode solves its ODE (scipy, rtol 1e-10), also
    after the force has left the beam and for an overdamped high mode."""
    from scipy.integrate import solve_ivp

    EI, m, _ = _bridge(case_dict(VERIFICATION))
    P, c, n = 1.0e5, 60.0, 60
    omega = fryba.mode_frequencies(SPAN, EI, m, n)
    omega_b = 0.02 * omega[0]
    t = np.linspace(0.0, SPAN / c, 400)
    ours = fryba.axle_train_deflection(16.0, t, [P], [0.0], c, SPAN, EI, m, omega_b / omega, n)
    literal = fryba.fryba_1972(16.0, t, P, c, SPAN, EI, m, omega_b, n)
    assert np.max(np.abs(ours - literal)) <= 1e-10 * np.max(np.abs(literal))
    # a slow crossing is quasi-static: under the load at midspan, PL³/(48EI)
    crawl = fryba.axle_train_deflection(16.0, np.array([16.0 / 0.5]), [P], [0.0], 0.5, SPAN, EI, m, 0.0, n)
    assert crawl[0] == pytest.approx(P * SPAN**3 / (48 * EI), rel=1e-3)

    T = SPAN / c
    s = np.linspace(0.0, 2.5 * T, 300)
    for mode, zeta in ((1, 0.02), (3, 0.0), (20, 1.7)):
        w, W, F = omega[mode - 1], mode * np.pi * c / SPAN, 2 * P / (m * SPAN)
        on, off = s[s <= T], s[s > T]
        forced = solve_ivp(lambda x, y, F=F, W=W, w=w, zeta=zeta: [y[1], F * np.sin(W * x) - 2 * zeta * w * y[1]
                                                                    - w * w * y[0]],
                           (0.0, T), [0.0, 0.0], t_eval=np.append(on, T), method="LSODA", rtol=1e-10, atol=1e-16)
        free = solve_ivp(lambda x, y, w=w, zeta=zeta: [y[1], -2 * zeta * w * y[1] - w * w * y[0]],
                         (T, s[-1]), forced.y[:, -1], t_eval=off, method="LSODA", rtol=1e-10, atol=1e-16)
        ode = np.concatenate([forced.y[0, :-1], free.y[0]])
        zetas = np.full(n, 0.1)
        zetas[mode - 1] = zeta
        q = fryba.moving_force_modes(s, P, c, SPAN, EI, m, zetas, n)[:, mode - 1]
        assert np.max(np.abs(q - ode)) <= 1e-6 * np.max(np.abs(ode))


#: Vehicle geometries of the moving-force FE runs: the paper's (axles at 0, −2.5, −17.5, −20 m), and one
#: whose axles are 34 m apart (0, −34, −68, −102 m), more than the span, so one force crosses alone.
GEOMETRIES = {"paper": None, "single": {"L1": 34.0, "L2": 34.0, "Lt": 17.0}}


@pytest.fixture(scope="module")
def moving_force_models() -> dict:
    """FE models of one moving-force vehicle (its 4 axle loads) on the verification bridge without track,
    l = 0.5 m, 4000 Newmark average-acceleration steps over the passage plus a 0.5 s free-vibration tail;
    bridge damping ζ = 0 and 0.02; keyed by (ζ, geometry)."""
    models = {}
    for zeta in (0.0, 0.02):
        for name, geometry in GEOMETRIES.items():
            d = case_dict(VERIFICATION)
            d["vehicle"]["model"] = "moving_force"
            if geometry:
                d["vehicle"]["geometry"] = geometry
            d["train"]["n_vehicles"] = 1
            d["bridges"][0]["damping_ratio"] = zeta
            d["mesh"]["element_length"] = 0.5
            d["analysis"].update(time_steps=4000, integrator={"method": "newmark", "beta": 0.25, "gamma": 0.5},
                                 free_vibration_time=0.5)
            models[zeta, name] = (d, build_model(parse_case(d)))
    return models


def _series_damping(d: dict, zeta: float, n_modes: int) -> np.ndarray:
    """ζ_n = α/(2ω_n) + βω_n/2 of the FE's Rayleigh damping (eq. 20) with α, β from the closed-form ω₁, ω₂."""
    EI, m, _ = _bridge(d)
    omega = fryba.mode_frequencies(SPAN, EI, m, n_modes)
    alpha, beta = fryba.rayleigh_coefficients(zeta, omega[0], omega[1])
    return fryba.rayleigh_zeta(alpha, beta, omega)


@pytest.mark.parametrize("zeta", [0.0, 0.02])
@pytest.mark.parametrize("speed", [30.0, 60.0, 96.0])
def test_single_moving_force_matches_fryba(moving_force_models, zeta, speed):
    """One constant force crossing the beam alone (the other axles of the vehicle are 34 m behind it and
    enter only after it has left): FE midspan deflection while it is on the beam, 0 ≤ t ≤ L/v, against
    Frýba's series — undamped his eq. (1.30) literally, damped the per-mode closed form with the FE's
    Rayleigh damping as ζ_n — max |FE − series| ≤ 1 % of the peak.  Measured: ≤ 7.1e-4 undamped,
    ≤ 1.1e-4 damped (dynamic peaks 1.06–1.56 times the static PL³/48EI)."""
    d, model = moving_force_models[zeta, "single"]
    EI, m, _ = _bridge(d)
    assert np.sort(model.vehicles.offset) == pytest.approx([-102.0, -68.0, -34.0, 0.0])
    history = solve_history(model, speed)
    on = history.time <= SPAN / speed * (1 + 1e-12)
    t, fe = history.time[on], history.monitors[MONITOR]["displacement"][on]
    P = model.vehicles.load[np.argmax(model.vehicles.offset)]
    if zeta == 0.0:
        series = fryba.fryba_1972(16.0, t, P, speed, SPAN, EI, m, omega_b=0.0, n_terms=40)
    else:
        series = fryba.moving_force_modes(t, P, speed, SPAN, EI, m, _series_damping(d, zeta, 40), 40) \
            @ np.sin(np.arange(1, 41) * np.pi / 2)
    peak = np.max(np.abs(series))
    assert peak > P * SPAN**3 / (48 * EI)  # the dynamic peak of a single force exceeds its static one here
    assert np.max(np.abs(fe - series)) <= 0.01 * peak


@pytest.mark.parametrize("zeta", [0.0, 0.02])
@pytest.mark.parametrize("speed", [30.0, 60.0, 96.0])
def test_moving_force_midspan_history_matches_fryba(moving_force_models, zeta, speed):
    """Midspan deflection of the FE under the vehicle's 4 constant axle loads (paper geometry) against the
    series solution superposed over the same axles (each a single force entering at −offset/v), 40
    modes, at every time step of the passage and of the tail: max |FE − series| ≤ 1 % of the peak.

    The FE's Rayleigh damping C = αM + βK (eq. 20, ζ at ω₁ and ω₂) is the series' per-mode damping
    ζ_n = α/(2ω_n) + βω_n/2 with α, β from the same ω₁, ω₂ (closed form, 1e-6 of the FE's eigen-values).
    Measured: ≤ 1.8e-4 of the peak undamped, ≤ 1.3e-5 damped."""
    d, model = moving_force_models[zeta, "paper"]
    EI, m, _ = _bridge(d)
    omega = fryba.mode_frequencies(SPAN, EI, m, 40)
    assert model.modes[0].omega[:2] == pytest.approx(omega[:2], rel=1e-5)
    history = solve_history(model, speed)
    fe = history.monitors[MONITOR]["displacement"]
    assert history.time[-1] == pytest.approx((SPAN + 20.0) / speed + 0.5, abs=2 * history.time[1])
    series = fryba.axle_train_deflection(16.0, history.time, model.vehicles.load, model.vehicles.offset, speed,
                                         SPAN, EI, m, _series_damping(d, zeta, 40), n_modes=40)
    peak = np.max(np.abs(series))
    assert peak > 1.5 * model.vehicles.load[0] * SPAN**3 / (48 * EI)  # a real multi-axle response, not zero
    assert np.max(np.abs(fe - series)) <= 0.01 * peak


# --- 2. vehicles crossing the beam: modal superposition ----------------------------------------------

@pytest.fixture(scope="module")
def verification_sweep() -> dict:
    """The FE results document of the verification case, all 101 speeds (10..110 m/s)."""
    return run_sweep(parse_case(case_dict(VERIFICATION)), workers=2)


@pytest.fixture(scope="module")
def modal_verification() -> dict:
    """Modal-superposition DMF of the verification case: 12 sine modes, 3000 Newmark steps per speed.

    (Converged: 10, 20 or 30 modes and 4000 steps change it by < 0.1 %.)"""
    d = case_dict(VERIFICATION)
    beam, train = _modal_beam(d, 12), _modal_full_train(d)
    r = d["analysis"]["speeds"]
    speeds = np.arange(r["start"], r["stop"] + r["step"] / 2, r["step"])
    crossing = modal_vbi.cross(beam, train, speeds, n_steps=3000)
    static = modal_vbi.static_midspan_max(beam, train)
    return {"speeds": speeds, "max": crossing.midspan.max(axis=1), "static": static,
            "dmf": crossing.midspan.max(axis=1) / static, "beam": beam, "train": train}


def test_modal_reference_reduces_to_fryba_for_a_light_wheel():
    """The modal code's beam, damping and stepping on their own: a 1 kg wheel (no suspension) is a
    moving force of 9.81 N; its midspan history matches the closed form within 0.1 % of the peak
    (measured 1e-5)."""
    d = case_dict(VERIFICATION)
    beam = _modal_beam(d, 20)
    train = modal_vbi.Train()
    train.wheel(0.0, 1.0)
    light = train.finish()
    assert light.P == pytest.approx([9.81])
    crossing = modal_vbi.cross(beam, light, np.array([60.0]), n_steps=2000)
    series = fryba.axle_train_deflection(16.0, crossing.time[0], light.P, [0.0], 60.0, SPAN, beam.EI, beam.m,
                                         beam.modal_zeta, n_modes=20)
    assert np.max(np.abs(crossing.midspan[0] - series)) <= 1e-3 * np.max(np.abs(series))


def test_verification_dmf_matches_modal_superposition(verification_sweep, modal_verification):
    """Lou 2007 Sect. 4 (5 four-wheelset vehicles, 32 m bridge, no track): the FE displacement DMF at
    midspan (10 elements, Wilson-θ 1.4, 2000 steps) against the modal solution (same full vehicle model,
    wheel masses on the beam, its own static equilibrium and closed-form static maximum) at every one of
    the 101 speeds: within 2 %.  Measured: max deviation 0.21 % (at 12 m/s); static maxima within 1e-6."""
    doc, ref = verification_sweep, modal_verification
    assert np.array(doc["speeds"]) == pytest.approx(ref["speeds"])
    disp = doc["monitors"][MONITOR]["displacement"]
    assert disp["static_max"] == pytest.approx(ref["static"], rel=1e-4)
    # static wheel loads: the reference solves its own vehicle statics; the FE takes eq. 28's formula
    model = build_model(parse_case(case_dict(VERIFICATION)))
    assert np.sort(model.vehicles.load) == pytest.approx(np.sort(ref["train"].P), rel=1e-12)
    fe = np.array(disp["dmf"])
    deviation = np.abs(fe / ref["dmf"] - 1)
    assert deviation.max() <= 0.02, f"max deviation {deviation.max():.4f} at {ref['speeds'][deviation.argmax()]} m/s"
    assert np.array(disp["max"]) == pytest.approx(ref["max"], rel=0.02)


def test_single_sprung_mass_matches_modal_superposition():
    """One wheel under a spring–mass.  The solver has no single-wheel vehicle, so the FE runs its `half`
    model with one vehicle made to behave as one: wheelsets 2·Lt = 0.1 m apart (the bridge feels them as
    one wheel of 2m_w under 2k_p, 2c_p), bogies L1 + L2 = 40 m apart, more than the 32 m span, so the
    front half vehicle (m_c/2 on k_s, c_s over the bogie) crosses the bridge alone, and the midspan
    maximum is taken while only it is on (t ≤ (L + 2Lt)/v, before the rear one enters at 40/v).

    Against it, 10..110 m/s in steps of 5, DMF within 2 %:
    * the modal code fed exactly the same half vehicle (measured 8e-5), also over the whole passage with
      the rear half vehicle on the vibrating bridge (measured 2.5e-4);
    * the modal code's literal one-wheel two-stage sprung mass (measured 2.1e-4)."""
    d = case_dict(VERIFICATION)
    veh = d["vehicle"]
    veh["model"] = "half"
    veh["car_body"].pop("pitch_inertia")
    Lt, Lb = 0.05, 20.0
    veh["geometry"] = {"L1": Lb, "L2": Lb, "Lt": Lt}
    d["train"]["n_vehicles"] = 1
    model = build_model(parse_case(d))
    fe_static = static_reference(model)["monitors"][MONITOR]["displacement"]["static_max"]
    speeds = np.arange(10.0, 111.0, 5.0)
    fe_window, fe_whole = [], []
    for v in speeds:
        history = solve_history(model, float(v))
        w = history.monitors[MONITOR]["displacement"]
        fe_window.append(w[history.time <= (SPAN + 2 * Lt) / v * (1 + 1e-12)].max() / fe_static)
        fe_whole.append(w.max() / fe_static)

    mc, mt = veh["car_body"]["mass"], veh["bogie"]["mass"]
    Jt, mw = veh["bogie"]["pitch_inertia"], veh["wheelset"]["mass"]
    kp, cp, ks, cs = (veh["primary"]["stiffness"], veh["primary"]["damping"],
                      veh["secondary"]["stiffness"], veh["secondary"]["damping"])
    beam = _modal_beam(d, 12)
    same = modal_vbi.half_vehicles(1, mc, mt, Jt, mw, kp, cp, ks, cs, Lb, Lb, Lt, d["train"]["Ld"])
    one_wheel = modal_vbi.sprung_mass([mc / 2, mt], [(ks, cs), (2 * kp, 2 * cp)], 2 * mw)
    assert np.sort(model.vehicles.load) == pytest.approx(np.sort(same.P), rel=1e-12)
    assert one_wheel.P[0] == pytest.approx(2 * model.vehicles.load[0], rel=1e-12)

    crossing = modal_vbi.cross(beam, same, speeds, n_steps=d["analysis"]["time_steps"])
    static = modal_vbi.static_midspan_max(beam, same)
    assert fe_static == pytest.approx(static, rel=1e-4)
    window = crossing.time <= ((SPAN + 2 * Lt) / speeds)[:, None] * (1 + 1e-12)
    modal_window = np.where(window, crossing.midspan, -np.inf).max(axis=1) / static
    modal_whole = crossing.midspan.max(axis=1) / static
    single = modal_vbi.cross(beam, one_wheel, speeds, n_steps=2000)
    modal_single = single.midspan.max(axis=1) / modal_vbi.static_midspan_max(beam, one_wheel)

    assert np.max(modal_window) > 1.5  # a real dynamic response in the range
    np.testing.assert_allclose(fe_window, modal_window, rtol=0.02)
    np.testing.assert_allclose(fe_whole, modal_whole, rtol=0.02)
    np.testing.assert_allclose(fe_window, modal_single, rtol=0.02)


# --- 3. resonance peaks of the verification case ------------------------------------------------------

@pytest.mark.parametrize("quantity", ["displacement", "moment"])
def test_verification_resonance_peaks(verification_sweep, quantity):
    """The paper, Sect. 4: v_res = 95.82/n m/s.  The largest DMF peak lies at 96 ± 2 m/s (measured: 97
    for the displacement, 94 for the moment) and a local peak at 32 ± 2 m/s stands at least 0.02 above
    the values 6 m/s either side (measured: at 31 m/s, +0.10 / +0.12 for the displacement and
    +0.11 / +0.11 for the moment)."""
    speeds = np.array(verification_sweep["speeds"])
    dmf = np.array(verification_sweep["monitors"][MONITOR][quantity]["dmf"], dtype=float)
    assert abs(speeds[np.argmax(dmf)] - 96.0) <= 2.0
    near = np.flatnonzero(np.abs(speeds - 32.0) <= 2.0)
    i = near[np.argmax(dmf[near])]
    assert dmf[i] >= dmf[i - 1] and dmf[i] >= dmf[i + 1], "no local maximum near 32 m/s"
    for side in (-6.0, 6.0):
        j = int(np.flatnonzero(np.isclose(speeds, speeds[i] + side))[0])
        assert dmf[i] - dmf[j] >= 0.02, f"DMF {dmf[i]:.4f} at {speeds[i]} vs {dmf[j]:.4f} at {speeds[j]} m/s"


# --- 4. convergence ------------------------------------------------------------------------------------

def test_verification_dmf_converged_in_mesh_and_time_step():
    """At 96 m/s, halving the element length (3.2 → 1.6 m) and doubling the time steps (2000 → 4000)
    changes the midspan DMF by < 1 % (measured 2e-5 for the displacement, 7e-5 for the moment)."""
    coarse = case_dict(VERIFICATION)
    fine = case_dict(VERIFICATION)
    fine["mesh"]["element_length"] = coarse["mesh"]["element_length"] / 2
    fine["analysis"]["time_steps"] = 2 * coarse["analysis"]["time_steps"]
    docs = [run_sweep(parse_case(d), speeds=[96.0]) for d in (coarse, fine)]
    for quantity in ("displacement", "moment"):
        a, b = (doc["monitors"][MONITOR][quantity]["dmf"][0] for doc in docs)
        assert a > 1.5
        assert abs(b / a - 1) < 0.01, f"{quantity}: {a:.5f} → {b:.5f}"
