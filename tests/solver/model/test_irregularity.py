"""Irregular track (issue 5): the case's ``irregularity`` (measured profile, PSD synthesis, sinusoid) enters
eq. (28) in both paths.  A sinusoidal profile excites the wheel–rail force at v/λ; a zero profile is the smooth
rail exactly; the same seed gives the same numbers and another seed others; the synthesis reproduces its
target PSD (variance over a period to 0.1 % of Σ S ΔΩ and 1 % of ∫S dΩ; Welch estimate within 15 % in
every band of a factor 1.6); the results document names the seed."""

import copy

import numpy as np
import pytest
from conftest import case_dict
from scipy.integrate import quad
from scipy.signal import welch

from solver import build_model, parse_case, run_sweep, solve_history, solve_speed
from solver.case.schema import PsdIrregularity
from solver.model.irregularity import build_irregularity, period_grid, smooth, spectrum, synthesise, waves
from tests.solver.case.test_case_validation import assert_error
from tests.solver.solve.test_paths_agree import assert_paths_agree

PSD = {"kind": "psd", "spectrum": "german_high", "seed": 11, "wavelength_min": 2.0, "wavelength_max": 80.0}


def with_irregularity(irregularity: dict | None, name: str = "lou2007-verification", time_steps: int = 400,
                      **changes) -> dict:
    d = copy.deepcopy(case_dict(name))
    d["analysis"]["time_steps"] = time_steps
    d["irregularity"] = irregularity
    d.update(changes)
    return d


def sampled(function, start: float, stop: float, step: float) -> dict:
    x = np.arange(start, stop + step / 2, step)
    return {"kind": "profile", "x": x.tolist(), "r": function(x).tolist()}


# --- the wheel–rail force ---------------------------------------------------------


@pytest.mark.parametrize("kind", ["profile", "sinusoid"])
def test_sinusoidal_profile_excites_the_contact_force_at_v_over_lambda(kind):
    """One vehicle at 40 m/s on the 32 m deck (no track: the deck surface) with r = A sin(2πx/λ),
    λ = 1.6 m: the contact force minus the smooth run's (the system is linear) peaks at v/λ = 25 Hz,
    within one FFT bin of the on-bridge window (1.25 Hz)."""
    lam, A, v = 1.6, 1e-3, 40.0
    spec = sampled(lambda x: A * np.sin(2 * np.pi * x / lam), 0.0, 32.0, lam / 16) if kind == "profile" else \
        {"kind": "sinusoid", "amplitude": A, "wavelength": lam}
    d = with_irregularity(spec, time_steps=2000, train={"n_vehicles": 1, "Ld": 6.0})
    model = build_model(parse_case(d))
    rough, flat = solve_history(model, v), solve_history(model, v, irregularity=smooth)
    for wheel in range(4):
        on = np.isfinite(rough.contact[:, wheel])
        dynamic = (rough.contact - flat.contact)[on, wheel]
        t = rough.time[on]
        amplitude = np.abs(np.fft.rfft((dynamic - dynamic.mean()) * np.hanning(dynamic.size)))
        f = np.fft.rfftfreq(dynamic.size, t[1] - t[0])
        assert abs(f[amplitude.argmax()] - v / lam) <= 1 / (t[-1] - t[0])
        assert amplitude.max() > 1e3 * np.median(amplitude)
        assert np.abs(dynamic).max() > 1e4  # m_w (2π v/λ)² A ≈ 44 kN: not lost in round-off


@pytest.mark.parametrize("path", ["woodbury", "direct"])
def test_zero_profile_is_exactly_the_smooth_rail(path):
    zero = sampled(lambda x: 0.0 * x, 0.0, 138.0, 0.5)
    d = with_irregularity(zero, name="lou2007-ex1-half")
    model = build_model(parse_case(d))
    assert model.irregularity is not smooth
    rough = numbers(solve_speed(model, 80.0, path))
    assert rough == numbers(solve_speed(model, 80.0, path, irregularity=smooth))
    d["irregularity"] = None
    assert rough == numbers(solve_speed(build_model(parse_case(d)), 80.0, path))


def numbers(result: dict) -> dict:
    """A speed's result without its warnings (a sampled profile warns where Δt is coarse for its sampling)."""
    return {k: v for k, v in result.items() if k != "warnings"}


def test_same_seed_same_numbers_other_seed_other_numbers():
    runs = {}
    for key, seed in (("a", 11), ("b", 11), ("c", 12)):
        model = build_model(parse_case(with_irregularity(dict(PSD, seed=seed), name="lou2007-ex1-full")))
        runs[key] = solve_speed(model, 90.0)
    assert runs["a"] == runs["b"]
    assert runs["a"]["contact"] != runs["c"]["contact"]
    assert runs["a"]["monitors"] != runs["c"]["monitors"]


@pytest.mark.parametrize("name, spec", [
    ("lou2007-ex1-full", PSD),
    ("lou2007-verification", dict(PSD, spectrum="fra_5", ramp=4.0)),
    ("lou2007-ex2-simple-spans", sampled(lambda x: 1e-3 * np.cos(x / 3.0) * np.sin(x / 1.1), 0.0, 228.0, 0.3)),
])
def test_paths_agree_on_case_irregularities(name, spec):
    length = parse_case(case_dict(name)).model_length
    if spec["kind"] == "profile":
        spec = sampled(lambda x: 1e-3 * np.cos(x / 3.0) * np.sin(x / 1.1), 0.0, length, 0.3)
    assert_paths_agree(with_irregularity(spec, name=name))


def test_results_document_names_the_seed():
    d = with_irregularity(PSD, time_steps=200)
    d["analysis"]["speeds"] = {"start": 50.0, "stop": 52.0, "step": 2.0}
    doc = run_sweep(parse_case(d))
    irr = doc["irregularity"]
    assert (irr["kind"], irr["spectrum"], irr["seed"]) == ("psd", "german_high", 11)
    assert (irr["wavelength_min"], irr["wavelength_max"], irr["n_waves"]) == (2.0, 80.0, 2000)
    assert 1e-4 < irr["rms"] < 1e-2
    d["irregularity"] = None
    assert "irregularity" not in run_sweep(parse_case(d))


# --- the profiles -------------------------------------------------------------------


def test_measured_profile_spline_is_exact_on_a_cubic():
    """A not-a-knot cubic spline reproduces a cubic: r, r′ and r″ exact between the samples."""
    def cubic(x):
        return 1e-6 * (x - 3.0) * (x - 10.0) * (x + 2.0)

    d = with_irregularity(sampled(cubic, -1.0, 33.0, 0.7))
    r = build_model(parse_case(d)).irregularity
    x = np.linspace(0.0, 32.0, 301)
    r0, r1, r2 = r(x)
    np.testing.assert_allclose(r0, cubic(x), atol=1e-15)
    np.testing.assert_allclose(r1, 1e-6 * (3 * x * x - 22 * x + 4), atol=1e-13)
    np.testing.assert_allclose(r2, 1e-6 * (6 * x - 22), atol=1e-12)
    assert [q.tolist() for q in r(np.array([-0.5, 32.5]))] == [[0.0, 0.0]] * 3  # off the deck: rigid smooth ground


def test_ramp_starts_and_ends_the_profile_at_rest():
    spec = PsdIrregularity(**PSD, ramp=5.0)
    r = build_irregularity(spec, 100.0)
    plain = build_irregularity(PsdIrregularity(**PSD), 100.0)
    for x in (0.0, 100.0):
        assert all(np.abs(q).max() < 1e-15 for q in r(np.array([x])))
    x = np.linspace(5.0, 95.0, 901)
    for a, b in zip(r(x), plain(x)):
        np.testing.assert_array_equal(a, b)
    x = np.linspace(0.0, 5.0, 20001)  # r′ is the derivative of r, r″ of r′ (finite differences)
    r0, r1, r2 = r(x)
    np.testing.assert_allclose(np.gradient(r0, x)[1:-1], r1[1:-1], atol=2e-4 * np.abs(r1).max())
    np.testing.assert_allclose(np.gradient(r1, x)[1:-1], r2[1:-1], atol=2e-3 * np.abs(r2).max())


def test_fft_grid_equals_the_sum_of_cosines():
    spec = PsdIrregularity(**PSD)
    dx, r = period_grid(spec)
    assert dx <= spec.wavelength_min / 32 and r.size * dx == pytest.approx(spec.period)
    j = np.arange(0, r.size, 97)
    np.testing.assert_allclose(r[j], synthesise(spec, j * dx), rtol=0, atol=1e-10 * np.abs(r).max())  # Ωx ~ 1e4 rad


@pytest.mark.parametrize("name", ["german_low", "german_high", "fra_1", "fra_6"])
def test_synthesis_reproduces_the_target_psd(name):
    spec = PsdIrregularity(kind="psd", spectrum=name, seed=3, wavelength_min=1.0, wavelength_max=100.0, n_waves=4000)
    dx, r = period_grid(spec)
    omega, amplitude, _ = waves(spec)
    band = (2 * np.pi / spec.wavelength_max, 2 * np.pi / spec.wavelength_min)
    assert r.var() == pytest.approx(np.sum(amplitude ** 2 / 2), rel=1e-3)  # one whole period
    assert r.var() == pytest.approx(quad(lambda w: spectrum(name, w), *band, limit=200)[0], rel=1e-2)
    f, P = welch(r, fs=1 / dx, nperseg=8192)  # one-sided, per cycle/m
    Omega, S = 2 * np.pi * f, P / (2 * np.pi)  # per rad/m
    edges = np.geomspace(0.1, 5.0, 9)  # bands of a factor 1.6, inside [2π/λ_max, 2π/λ_min]
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (Omega >= lo) & (Omega < hi)
        assert np.mean(S[sel]) / np.mean(spectrum(name, Omega[sel])) == pytest.approx(1.0, abs=0.15), (lo, hi)


def test_spectra_are_the_published_formulas():
    w = np.array([0.1, 1.0, 3.0])
    np.testing.assert_allclose(spectrum("german_low", w),
                               4.032e-7 * 0.8246 ** 2 / ((w * w + 0.0206 ** 2) * (w * w + 0.8246 ** 2)))
    np.testing.assert_allclose(spectrum("german_high", w) / spectrum("german_low", w), 1.080e-6 / 4.032e-7)
    np.testing.assert_allclose(spectrum("fra_6", w), 0.25 * 0.0339e-4 * 0.8245 ** 2 / (w * w * (w * w + 0.8245 ** 2)))
    assert spectrum("fra_1", 1.0) > spectrum("fra_3", 1.0) > spectrum("fra_6", 1.0)


# --- validation ------------------------------------------------------------------------


@pytest.mark.parametrize("spec, path, words", [
    (sampled(lambda x: 1e-3 * np.sin(x), 0.0, 20.0, 0.5), "$.irregularity.x", ("cover", "32.0 m")),
    ({"kind": "profile", "x": [0.0, 10.0, 10.0, 40.0], "r": [0.0] * 4}, "$.irregularity.x[2]", ("increase",)),
    ({"kind": "profile", "x": [0.0, 10.0, 20.0, 40.0], "r": [0.0] * 5}, "$.irregularity.r", ("4 positions",)),
    ({"kind": "profile", "x": [0.0, 10.0, 20.0, 40.0], "r": [0.0, 0.5, 0.0, 0.0]}, "$.irregularity.r[1]", ("0.1",)),
    (dict(PSD, wavelength_max=1.0), "$.irregularity.wavelength_max", ("exceed",)),
    (dict(PSD, spectrum="german"), "$.irregularity.spectrum", ("german_low",)),
    (dict(PSD, n_waves=16, wavelength_min=0.5), "$.irregularity.n_waves", ("repeat", "more waves")),
    (dict(PSD, seed=-1), "$.irregularity.seed", ("greater than or equal",)),
    (dict(PSD, ramp=20.0), "$.irregularity.ramp", ("do not fit",)),
    ({"kind": "sinusoid", "amplitude": 1e-3}, "$.irregularity.wavelength", ("required",)),
    ({"kind": "wavy"}, "$.irregularity", ("profile", "psd", "sinusoid")),
])
def test_irregularity_validation(spec, path, words):
    assert_error(with_irregularity(spec), path, *words)
