"""Bridge natural frequencies (docs/theory.md, the modes) and the Rayleigh damping of eq. 20."""

import copy

import numpy as np
import pytest
import scipy.linalg
from conftest import case_dict

from solver import build_model, case_summary, parse_case
from solver.model.elements import beam_stiffness, consistent_mass

RTOL = 1e-3  # ±0.1 %


def model_of(d: dict):
    return build_model(parse_case(d))


def without_track(d: dict) -> dict:
    """The same bridges without the track: bridge monitors only, shifted to x from the first bridge."""
    d = copy.deepcopy(d)
    start = d["track"]["left_approach"]
    d["track"] = None
    d["monitors"] = [dict(m, x=m["x"] - start) for m in d["monitors"] if m["on"] == "bridge"]
    return d


def test_verification_bridge_first_frequency():
    """32 m simply supported bridge of Table 1: ω1 = 25.62 rad/s (= π²/L² √(EI/m) = 25.616)."""
    omega = case_summary(model_of(case_dict("lou2007-verification")))["bridge_modes"][0]["omega"]
    assert omega[0] == pytest.approx(25.62, rel=RTOL)
    b = case_dict("lou2007-verification")["bridges"][0]
    exact = (np.pi / 32.0) ** 2 * np.sqrt(b["E"] * b["I"] / b["mass_per_length"]) * np.arange(1, 4) ** 2
    np.testing.assert_allclose(omega[:3], exact, rtol=RTOL)


@pytest.mark.parametrize("name", ["lou2007-ex1-full", "lou2007-ex1-half"])
def test_example1_continuous_bridge_frequencies(name):
    """3 × 30 m continuous bridge: ω1 = 29.145, ω2 = 37.349 rad/s (the paper's 37.215 is a formula's)."""
    modes = case_summary(model_of(case_dict(name)))["bridge_modes"]
    assert len(modes) == 1 and modes[0]["bridge"] == 0
    omega, f = modes[0]["omega"], modes[0]["frequency_hz"]
    assert omega[0] == pytest.approx(29.145, rel=RTOL)
    assert omega[1] == pytest.approx(37.349, rel=RTOL)
    np.testing.assert_allclose(f, np.array(omega) / (2 * np.pi), rtol=1e-12)


def test_frequencies_do_not_depend_on_the_track():
    """Each bridge's modes are those of the bare bridge (eq. 20), with or without track on it."""
    d = case_dict("lou2007-ex1-full")
    with_track, bare = model_of(d).modes[0].omega, model_of(without_track(d)).modes[0].omega
    np.testing.assert_allclose(with_track, bare, rtol=1e-10)


def test_series_of_simple_spans_has_modes_per_bridge():
    """Example 2: three simply supported 30 m bridges, each ω_n = n² ω1 with ω1 = 29.145 rad/s."""
    modes = case_summary(model_of(case_dict("lou2007-ex2-simple-spans")))["bridge_modes"]
    assert [m["bridge"] for m in modes] == [0, 1, 2]
    for m in modes:
        np.testing.assert_allclose(m["omega"][:3], 29.145 * np.array([1.0, 4.0, 9.0]), rtol=RTOL)


def rayleigh(zeta: float, w1: float, w2: float) -> tuple[float, float]:
    """α, β of eq. 20."""
    return 2 * zeta * w1 * w2 / (w1 + w2), 2 * zeta / (w1 + w2)


def modal_damping(model) -> tuple[np.ndarray, np.ndarray]:
    """(ω, ζ) of the assembled structure: ζ_n = φ_nᵀ C φ_n / (2 ω_n φ_nᵀ M φ_n) for M-normalised φ."""
    w2, phi = scipy.linalg.eigh(model.K_s.toarray(), model.M_s.toarray())
    omega = np.sqrt(w2)
    C = model.C_s.toarray()
    return omega, np.einsum("in,ij,jn->n", phi, C, phi) / (2 * omega)


@pytest.mark.parametrize("name, zeta", [("lou2007-verification", 0.02), ("lou2007-ex3-damping-0.04", 0.04),
                                        ("lou2007-ex3-damping-0.00", 0.0)])
def test_bare_bridge_modal_damping_is_zeta_at_omega1_and_omega2(name, zeta):
    """C_b1 = αM + βK_b1 (eq. 20) gives the bare bridge exactly ζ at ω1 and ω2, and α/(2ω) + βω/2 elsewhere."""
    d = case_dict(name)
    if d["track"] is not None:
        d = without_track(d)
    model = model_of(d)
    omega, ratio = modal_damping(model)
    np.testing.assert_allclose(omega[:8], model.modes[0].omega, rtol=1e-9)
    np.testing.assert_allclose(ratio[:2], zeta, rtol=1e-9, atol=1e-15)
    alpha, beta = rayleigh(zeta, omega[0], omega[1])
    np.testing.assert_allclose(ratio, alpha / (2 * omega) + beta * omega / 2, rtol=1e-8, atol=1e-15)
    if zeta:
        assert ratio[2] > zeta  # Rayleigh damping grows above ω2


@pytest.mark.parametrize("name", ["lou2007-ex1-full", "lou2007-ex2-simple-spans"])
def test_bridge_damping_under_track_is_rayleigh_plus_bed(name):
    """With track, each bridge element's C is αM_e + βK_e (its own ω1, ω2) plus the rail-bed c_rb ∫NᵀN,
    which also couples it (with a minus sign) to the rail above: C_own + C_partner = αM_e + βK_e."""
    d = case_dict(name)
    model = model_of(d)
    zeta = d["bridges"][0]["damping_ratio"]
    for i, mode in enumerate(model.modes):
        alpha, beta = rayleigh(zeta, mode.omega[0], mode.omega[1])
        elements = [el for el in model.elements if el.beam == i + 1]
        assert len(elements) == sum(d["bridges"][i]["spans"]) / d["mesh"]["element_length"]
        for el in elements:
            K_bare = el.K_own + el.K_partner  # the bed's k_rb ∫NᵀN cancels
            np.testing.assert_allclose(el.C_own + el.C_partner, alpha * el.M_own + beta * K_bare,
                                       rtol=1e-12, atol=1e-12 * np.abs(el.C_own).max())



@pytest.mark.parametrize("rail_ends", ["pinned", "free"])
def test_rail_rayleigh_damping_from_its_first_two_elastic_modes(rail_ends):
    """The rail's own Rayleigh damping (ζ_r) C = αM_r + βK_r1 takes ω1, ω2 of the rail on its bed over
    rigid ground (the bare rail's own modes over the whole track are far below anything the rail does:
    0.15 rad/s on Example 2, which would make β absurd); the bed has no rigid-body modes."""
    d = case_dict("lou2007-ex2-simple-spans")
    d["track"]["rail_ends"] = rail_ends
    d["track"]["rail"]["damping_ratio"] = 0.05
    model = model_of(d)
    track, l = model.case.track, model.l
    Ke, Me = beam_stiffness(track.rail.E * track.rail.I, l), consistent_mass(track.rail.mass_per_length, l)
    Kb = consistent_mass(track.bed.stiffness, l)
    rail = [el for el in model.elements if el.beam == 0]
    dofs = np.unique(np.concatenate([el.own for el in rail]))
    dofs = dofs[dofs >= 0]
    local = np.full(model.n_structure + 1, -1)
    local[dofs] = np.arange(dofs.size)
    K, M = np.zeros((dofs.size, dofs.size)), np.zeros((dofs.size, dofs.size))
    for el in rail:
        keep = el.own >= 0
        at = np.ix_(local[el.own[keep]], local[el.own[keep]])
        K[at] += (Ke + Kb)[np.ix_(keep, keep)]
        M[at] += Me[np.ix_(keep, keep)]
    omega = np.sqrt(np.clip(scipy.linalg.eigh(K, M, eigvals_only=True), 0.0, None))
    assert omega[0] > 0.9 * np.sqrt(track.bed.stiffness / track.rail.mass_per_length)  # ≈ √(k_rb/m_r)
    alpha, beta = rayleigh(0.05, omega[0], omega[1])
    bed_c = consistent_mass(track.bed.damping, l)
    for el in rail:
        np.testing.assert_allclose(el.C_own - bed_c, alpha * Me + beta * Ke, rtol=1e-6,
                                   atol=1e-9 * np.abs(el.C_own).max())
