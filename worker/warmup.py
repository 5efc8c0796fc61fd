"""Loading the solver's compiled kernels once in the worker's main process, before it forks its pool.

numba loads each kernel from its cache on the first call in a process, and the first call of any kernel
first sets numba itself up: about 0.3–0.5 s of a process, before the kernels' own loading.  A pool child
that did this on its first block would add it to that job (the "cold" job).  :func:`warm_up` solves two
small cases — the paper's vehicle on a track on the finite-element path, with Hertz contact (the default)
and with the paper preset's rigid contact (each has a kernel of its own), and moving forces on the modal
path — one speed each, so that every kernel a block calls is loaded in the main process, and each pool
child, forked from it, starts with them.  A warm-up that fails is logged and the worker starts anyway
(its blocks then load what they need themselves).  No model of a job is built or cached here
(:func:`app.core.cache.forget` runs in each child anyway).
"""

from __future__ import annotations

import logging
import time

import solver

log = logging.getLogger(__name__)

_SPAN = {"spans": [10.0], "E": 3.0e10, "I": 0.8, "mass_per_length": 15000.0, "damping_ratio": 0.02}
_SPEED = {"start": 50.0, "stop": 50.0, "step": 1.0}
_TRACK = {"left_approach": 6.0, "right_approach": 6.0, "rail": {"E": 2.06e11, "I": 4.074e-5, "mass_per_length": 103.0,
          "damping_ratio": 0.0}, "bed": {"stiffness": 1.316e8, "damping": 6.42e4}, "rail_ends": "pinned"}
_VEHICLE_ON_TRACK = {"name": "warm-up: one vehicle on a 10 m span with track", "train": {
    "library": "lou2007-table1", "n_vehicles": 1}, "track": _TRACK, "bridges": [_SPAN], "mesh": {"element_length": 2.0},
    "analysis": {"speeds": _SPEED, "time_steps": 50}}
#: Small cases, the finite-element path (the paper's vehicle on a track, Hertz and rigid contact) and the modal
#: one (moving forces, no track): a few milliseconds each once loaded.
WARM_UP_CASES = (
    _VEHICLE_ON_TRACK,
    {**_VEHICLE_ON_TRACK, "preset": "paper"},
    {"name": "warm-up: two moving forces on a 10 m span", "train": {"axles": [{"x": 0.0, "load": 1.0e5},
     {"x": 3.0, "load": 1.0e5}]}, "track": None, "bridges": [_SPAN], "mesh": {"element_length": 2.0},
     "analysis": {"speeds": _SPEED, "time_steps": 50, "solution": "modal"}},
)


def warm_up() -> bool:
    """Solve one speed of each of :data:`WARM_UP_CASES` here; False (after a warning) if that failed."""
    started = time.perf_counter()
    try:
        for document in WARM_UP_CASES:
            solver.solve_speed(solver.build_model(solver.parse_case(document)), _SPEED["start"])
    except Exception as exc:  # never a reason not to start: the blocks load the kernels themselves
        log.warning("the solver's warm-up failed, the first blocks load the kernels: %s: %s", type(exc).__name__,
                    exc)
        return False
    log.info("solver kernels loaded in %.2f s", time.perf_counter() - started)
    return True
