"""State histories shared by the finite-element solution paths."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class StateHistory:
    """u, u̇, ü at t_k = k·Δt, k = 0..n_steps: arrays (n_steps + 1, n_dof), or of the DOFs ``columns`` names
    (``columns[dof]`` the column of a DOF, −1 not kept) where a path keeps only those the results read; then
    ``contact`` (n_steps + 1, W) holds the contact forces the path computed [N]."""

    dt: float
    U: np.ndarray
    V: np.ndarray
    A: np.ndarray
    columns: np.ndarray | None = None
    contact: np.ndarray | None = None

    @classmethod
    def empty(cls, n_steps: int, n_dof: int, dt: float) -> StateHistory:
        return cls(dt, *(np.zeros((n_steps + 1, n_dof)) for _ in range(3)))

    @property
    def time(self) -> np.ndarray:
        return np.arange(self.U.shape[0]) * self.dt

    def after(self, steps: int) -> StateHistory:
        """The history from step ``steps`` on, its time counted from there."""
        if not steps:
            return self
        return StateHistory(self.dt, self.U[steps:], self.V[steps:], self.A[steps:], self.columns,
                            None if self.contact is None else self.contact[steps:])

    def record(self, k: int, u: np.ndarray, v: np.ndarray, a: np.ndarray) -> None:
        self.U[k], self.V[k], self.A[k] = u, v, a
