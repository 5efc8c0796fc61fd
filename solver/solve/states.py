"""State histories shared by the finite-element solution paths."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class StateHistory:
    """u, u̇, ü of every DOF at t_k = k·Δt, k = 0..n_steps: arrays (n_steps + 1, n_dof)."""

    dt: float
    U: np.ndarray
    V: np.ndarray
    A: np.ndarray

    @classmethod
    def empty(cls, n_steps: int, n_dof: int, dt: float) -> StateHistory:
        return cls(dt, *(np.zeros((n_steps + 1, n_dof)) for _ in range(3)))

    @property
    def time(self) -> np.ndarray:
        return np.arange(self.U.shape[0]) * self.dt

    def after(self, steps: int) -> StateHistory:
        """The history from step ``steps`` on, its time counted from there."""
        return StateHistory(self.dt, self.U[steps:], self.V[steps:], self.A[steps:]) if steps else self

    def record(self, k: int, u: np.ndarray, v: np.ndarray, a: np.ndarray) -> None:
        self.U[k], self.V[k], self.A[k] = u, v, a
