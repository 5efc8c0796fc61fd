"""The modal fast path (solver.solve.modal) against the finite-element path, and where it is used."""

import math

import numpy as np
import pytest
import scipy.linalg

from solver import CaseError, build_model, case_summary, parse_case, run_sweep, solve_speed
from solver.case import modal_path_problem, uses_modal
from solver.solve.modal import step_coefficients
from solver.sweep import static_reference

L, MASS, F1 = 20.0, 15_000.0, 5.0
EI = MASS * (2 * math.pi * F1 * L ** 2 / math.pi ** 2) ** 2  # f1 = 5 Hz, f3 = 45 Hz


def span_case(solution="modal", l=1.0, dt=1e-3, speed=90.0, train="HSLM-A1", **extra) -> dict:
    d = {"name": "20 m span", "train": {"library": train}, "track": None,
         "bridges": [{"spans": [L], "E": 3e10, "I": EI / 3e10, "mass_per_length": MASS, "damping_ratio": 0.02}],
         "mesh": {"element_length": l},
         "analysis": {"speeds": {"start": speed, "stop": speed, "step": 1.0}, "time_steps": 10, "dt_max": dt,
                      "solution": solution},
         "monitors": [{"name": "mid", "on": "bridge", "x": 10.0}, {"name": "quarter", "on": "bridge", "x": 5.0}]}
    d.update(extra)
    return d


def peaks(result: dict, name: str) -> dict:
    m = result["monitors"][name]
    return {"w_max": m["displacement"]["max"], "w_min": m["displacement"]["min"], "M_max": m["moment"]["max"],
            "M_min": m["moment"]["min"], "a": m["acceleration"]["max_abs"],
            "a_filtered": m["acceleration"]["filtered_max_abs"]}


# 90 m/s: HSLM-A1 (D = 18 m) at resonance f1·D; 55.6 m/s (200 km/h) off resonance; 111 m/s (400 km/h), top speed
@pytest.mark.parametrize("speed", [55.6, 90.0, 111.1])
def test_modal_peaks_within_1_percent_of_finite_elements_on_a_converged_mesh(speed):
    """FE: l = 0.5 m, Δt = 0.25 ms (halving either changes its peaks by < 0.2 %); modal: Δt = 1 ms."""
    fe = solve_speed(build_model(parse_case(span_case("finite_element", l=0.5, dt=2.5e-4, speed=speed))), speed)
    modal = solve_speed(build_model(parse_case(span_case("modal", speed=speed))), speed)
    assert modal["solution"] == "modal" and "solution" not in fe
    for name in ("mid", "quarter"):
        f, m = peaks(fe, name), peaks(modal, name)
        for key in ("w_max", "M_max", "a", "a_filtered"):
            assert m[key] == pytest.approx(f[key], rel=0.01), (name, key)
        assert abs(m["w_min"] - f["w_min"]) <= 0.01 * f["w_max"]  # hogging extremes, relative to the peak
        assert abs(m["M_min"] - f["M_min"]) <= 0.01 * f["M_max"]


def test_modal_peaks_converge_in_the_time_step():
    for speed in (70.0, 90.0):
        a = peaks(solve_speed(build_model(parse_case(span_case(speed=speed))), speed), "mid")
        b = peaks(solve_speed(build_model(parse_case(span_case(dt=5e-4, speed=speed))), speed), "mid")
        for key in ("w_max", "M_max", "a", "a_filtered"):
            assert a[key] == pytest.approx(b[key], rel=0.01), key


def test_static_reference_from_influence_lines_equals_the_finite_elements():
    model = build_model(parse_case(span_case(l=0.5, train="HSLM-A7")))
    fe, modal = static_reference(model, modal=False), static_reference(model, modal=True)
    assert fe["positions"] == modal["positions"]
    for name, quantities in fe["monitors"].items():
        for q, block in quantities.items():
            for key, value in block.items():
                assert modal["monitors"][name][q][key] == pytest.approx(value, rel=1e-9, abs=1e-12)
    # midspan moment of HSLM-A7 at its worst position: a closed-form number (sum of P·x(L−x)/L/... from the axles)
    assert modal["monitors"]["mid"]["moment"]["static_max"] == pytest.approx(2655250.0, rel=1e-9)


def test_solution_selection():
    assert modal_path_problem(parse_case(span_case("finite_element"))) is None
    assert uses_modal(parse_case(span_case("auto"))) and not uses_modal(parse_case(span_case("finite_element")))
    doc = run_sweep(parse_case(span_case("auto")))
    assert doc["solver"]["solution"] == "modal"
    fe_doc = run_sweep(parse_case(span_case("finite_element", dt=5e-3)))
    assert "solution" not in fe_doc["solver"]  # a finite-element document as before
    continuous = span_case("auto", bridges=[dict(span_case()["bridges"][0], spans=[10.0, 10.0])])
    assert not uses_modal(parse_case(continuous)) and "continuous" in modal_path_problem(parse_case(continuous))
    with pytest.raises(CaseError) as err:
        parse_case(dict(continuous, analysis=dict(continuous["analysis"], solution="modal")))
    assert err.value.errors[0]["path"] == "$.analysis.solution" and "does not apply" in err.value.errors[0]["msg"]
    vehicles = span_case("modal", train="lou2007-table1")
    with pytest.raises(CaseError) as err:
        parse_case(vehicles)
    assert "moving forces" in err.value.errors[0]["msg"]
    assert not uses_modal(parse_case(dict(vehicles, analysis=dict(vehicles["analysis"], solution="auto"))))


def test_modal_summary_and_document_have_the_usual_shape():
    case = parse_case(span_case("modal"))
    model = build_model(case)
    summary = case_summary(model)
    assert summary["static"]["monitors"]["mid"]["displacement"]["static_max"] > 0
    doc = run_sweep(case)
    mid = doc["monitors"]["mid"]
    assert mid["displacement"]["dmf"][0] == mid["displacement"]["max"][0] / mid["displacement"]["static_max"]
    assert doc["contact"]["min_force"] == [170e3] and doc["contact"]["max_force"] == [170e3]
    assert np.isfinite(mid["acceleration"]["filtered_max_abs"][0])


def test_modal_history_gives_the_per_speed_peaks():
    from solver import solve_history
    from solver.model.modes import filter_cutoff_hz
    from solver.post.signal import lowpass

    model = build_model(parse_case(span_case("modal", speed=80.0)))
    history, result = solve_history(model, 80.0), solve_speed(model, 80.0)
    dt = result["dt"]
    assert history.time.size == result["time_steps"] + 1 and history.time[1] == pytest.approx(dt)
    for name in ("mid", "quarter"):
        s, r = history.monitors[name], result["monitors"][name]
        assert s["displacement"].max() == r["displacement"]["max"]
        assert max(s["moment"].max(), history.crossings[name].max()) == r["moment"]["max"]  # (read at the axles)
        assert np.abs(s["acceleration"]).max() == r["acceleration"]["max_abs"]
        cutoff = filter_cutoff_hz(model.modes[0].omega / (2 * np.pi))
        assert np.abs(lowpass(s["acceleration"], dt, cutoff)).max() == r["acceleration"]["filtered_max_abs"]
    on = np.isfinite(history.contact)
    assert on.any(axis=0).all() and np.all(history.contact[on] == 170e3)


def test_two_simple_spans_in_series_agree_with_finite_elements():
    """Decks in series without track are independent: each is its own modal system."""
    bridge = span_case()["bridges"][0]
    extra = {"bridges": [bridge, dict(bridge, spans=[15.0], damping_ratio=0.01)],
             "monitors": [{"name": "mid0", "on": "bridge", "x": 10.0}, {"name": "mid1", "on": "bridge", "x": 27.5},
                          {"name": "joint1", "on": "bridge", "x": 20.0, "bridge": 1}]}
    fe = solve_speed(build_model(parse_case(span_case("finite_element", l=0.5, dt=2.5e-4, speed=75.0, **extra))), 75.0)
    modal = solve_speed(build_model(parse_case(span_case("modal", l=0.5, speed=75.0, **extra))), 75.0)
    for name in ("mid0", "mid1"):
        f, m = peaks(fe, name), peaks(modal, name)
        for key in ("w_max", "M_max", "a_filtered"):
            assert m[key] == pytest.approx(f[key], rel=0.01), (name, key)
    assert modal["monitors"]["joint1"]["displacement"]["max"] == 0.0  # the support of the second deck


def _expm_coefficients(omega, zeta, dt):
    """(Φ, c_a, c_b) from the matrix exponential of the augmented system [q, q̇, u, u̇] (the definition)."""
    A = np.zeros((4, 4))
    A[0, 1], A[1, 0], A[1, 1], A[1, 2], A[2, 3] = 1.0, -omega * omega, -2 * zeta * omega, 1.0, 1.0
    E = scipy.linalg.expm(A * dt)
    g0, g1 = E[:2, 2], E[:2, 3] / dt  # responses to u = 1 and to u = τ/Δt over the step
    return E[:2, :2], g0 - g1, g1


@pytest.mark.parametrize("zeta", [0.0, 0.001, 0.02, 0.3, 0.99, 1.0, 1.01, 3.0, 7.0])
def test_step_coefficients_equal_the_matrix_exponential(zeta):
    """Closed form and series (solver.solve.modal.step_coefficients) against scipy's expm over ω Δt from 1e-4
    to 30, in the scaled state [ω q, q̇] where every coefficient is dimensionless: within 2e-12 of the largest."""
    dt = 1e-3
    omega = np.logspace(-4, 1.5, 45) / dt
    Phi, ca, cb = step_coefficients(omega, np.full(omega.size, zeta), dt)
    for n, w in enumerate(omega):
        D = np.array([w, 1.0])
        for got, want, scale in zip((Phi[n], ca[n], cb[n]), _expm_coefficients(w, zeta, dt),
                                    (D[:, None] / D[None, :], D * w, D * w)):
            got, want = got * scale, want * scale
            assert np.abs(got - want).max() <= 2e-12 * np.abs(want).max(), (w * dt, zeta)
