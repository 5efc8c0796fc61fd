"""The table of A_ss0⁻¹ rows the Woodbury kernels read (solver.solve.woodbury.inverse_rows): its windows hold the
rows to rounding (the zeros read outside them included) and stay short on a long bridge (the memory and time
of the table grow with the window, not with the model)."""

import copy

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from conftest import case_dict

from solver import build_model, parse_case
from solver.solve.integrators import StepRule
from solver.solve.woodbury import banded_factor, profile_reach, running_table
from solver.sweep import time_grid


def effective_matrix(model, speed: float):
    """A_ss0 = K_s + c0 M_s + c1 C_s of the case's time step at ``speed`` [m/s]."""
    rule = StepRule.from_case(model.case.analysis.integrator, time_grid(model, speed).dt)
    c = rule.coefficients
    return (model.K_s + c[4] * model.M_s + c[5] * model.C_s).tocsr()


def table_of(model, A):
    """The kernels' table of A_ss0⁻¹ rows for the effective matrix ``A``."""
    F = banded_factor(A)[0]
    return running_table(model, F, profile_reach(F))


def row_of(table, dof: int, n: int) -> np.ndarray:
    data, start, lo, length, run_index = table
    r = run_index[dof]
    row = np.zeros(n)
    row[lo[r]:lo[r] + length[r]] = data[start[r]:start[r] + length[r]]
    return row


def example(spans: int = 3, default_model: bool = False) -> dict:
    d = copy.deepcopy(case_dict("lou2007-ex1-full"))
    d["bridges"][0]["spans"] = [30.0] * spans
    d.pop("monitors")
    if default_model:
        d.pop("preset")
    return d


@pytest.mark.parametrize("default_model, speed", [(False, 20.0), (False, 200.0), (True, 20.0), (True, 150.0)])
def test_the_windows_hold_the_rows_of_the_inverse_to_rounding(default_model, speed):
    """Every column of a row: inside its window the tabulated entry, outside it the zero the kernels read (the
    flexibility of two wheels far apart, a wheel's influence far from it)."""
    model = build_model(parse_case(example(default_model=default_model)))
    A = effective_matrix(model, speed)
    table = table_of(model, A)
    running = np.unique(model.running_dofs[model.running_dofs >= 0])
    some = running[:: max(1, running.size // 40)]
    E = np.zeros((model.n_structure, some.size))
    E[some, np.arange(some.size)] = 1.0
    exact = spla.spsolve(A.tocsc(), E).T
    for k, dof in enumerate(some):
        assert np.abs(row_of(table, dof, model.n_structure) - exact[k]).max() <= 1e-13 * np.abs(exact[k]).max()


def test_on_a_long_bridge_the_table_is_a_band_not_a_square():
    """54 spans of 30 m (4361 DOF, paper preset) at 200 m/s: the rows reach as far as they decay, a small part of
    the 1.6 km model."""
    model = build_model(parse_case(example(spans=54)))
    data, start, lo, length, run_index = table_of(model, effective_matrix(model, 200.0))
    assert length.max() < model.n_structure / 4, (length.max(), model.n_structure)
    assert data.size < 0.25 * start.size * model.n_structure
