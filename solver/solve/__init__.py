"""The solution paths: from a model and a speed to the state history.

* :mod:`solver.solve.integrators` — Newmark-β and Wilson-θ as one step rule;
* :mod:`solver.solve.direct` — eq. (1) assembled and solved by sparse LU at every step (the reference);
* :mod:`solver.solve.woodbury` — one banded factorisation per speed, the wheels as a rank-W update (fast);
* :mod:`solver.solve.modal` — exact-in-time modal stepping for moving forces on simple spans;
* :mod:`solver.solve.states` — the state history the finite-element paths fill.
"""
