"""Benchmark: the HSLM-A1…A10 envelope as moving forces on a 20 m simply supported span.

Run:  python bench/bench_hslm.py [--quick]

The bridge (issue 5): L = 20 m, m = 15 t/m, f1 = 5 Hz ⇒ EI = m (2π f1 L²/π²)² = 2.432e10 N m²,
ζ = 2 %, no track, monitor at midspan; speeds 120 to 400 km/h in steps of 5 km/h (57 speeds); the
ten HSLM-A trains of EN 1991-2 as moving axle forces.  Deck accelerations count up to
max(30 Hz, 1.5 f1, f3) = 45 Hz (f3 = 45 Hz), so Δt ≤ 1 ms (22 samples a period at 45 Hz) and the
element length l = 1 m (the static reference; the modal path's modes are exact).

Prints (and writes bench/results/bench_hslm.json):
* wall time of the envelope through the project's solver (``solver.run_sweep`` of the one case listing
  the ten trains, modal fast path), warm (numba kernels loaded) and the first (cold) run;
* convergence: the largest relative change of any peak (displacement max, moment max, raw and
  filtered acceleration, every train and speed) when Δt is halved and when l is halved;
* the modal path against the finite-element path (l = 0.5 m, Δt = 0.25 ms) at a few speeds;
* the envelope's peaks and the governing trains.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

from solver import build_model, parse_case, run_sweep, solve_speed  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: The envelope as one case (``"solution": "auto"``), as ``ttbi sweep`` runs it (bench/bench_process.py).
CASE = ROOT / "bench" / "cases" / "hslm-a-20m-envelope.json"
L, MASS, F1 = 20.0, 15_000.0, 5.0
EI = MASS * (2 * math.pi * F1 * L ** 2 / math.pi ** 2) ** 2  # the case's E I
TRAINS = [f"HSLM-A{i}" for i in range(1, 11)]
KMH = 1 / 3.6
PEAKS = (("displacement", "max"), ("moment", "max"), ("acceleration", "max_abs"), ("acceleration", "filtered_max_abs"))


def bench_case(l: float = 1.0, dt: float = 1e-3, solution: str = "modal", speeds_kmh=(120.0, 400.0, 5.0),
               trains=TRAINS) -> dict:
    """:data:`CASE` (the envelope as a user runs it) with element length ``l``, Δt ≤ ``dt``, ``solution``,
    the speeds ``(start, stop, step)`` in km/h and ``trains``."""
    start, stop, step = speeds_kmh
    case = json.loads(CASE.read_text())
    case["name"] = f"HSLM-A envelope, 20 m simply supported span, f1 = 5 Hz ({solution}, l = {l} m, dt = {dt} s)"
    case["trains"] = [{"library": t} for t in trains]
    case["mesh"]["element_length"] = l
    case["analysis"].update(speeds={"start": start * KMH, "stop": stop * KMH, "step": step * KMH}, dt_max=dt,
                            solution=solution)
    return case


def peaks(document: dict) -> dict:
    """(train, quantity, stat) → per-speed list, for every train of the document."""
    out = {}
    for train, block in document["per_train"].items():
        e = block["monitors"]["midspan"]
        for q, s in PEAKS:
            out[(train, q, s)] = e[q][s]
    return out


def largest_change(a: dict, b: dict) -> tuple[float, str]:
    worst, where = 0.0, ""
    for key, values in a.items():
        for i, (x, y) in enumerate(zip(values, b[key])):
            change = abs(x - y) / abs(y)
            if change > worst:
                worst, where = change, f"{key[0]} {key[1]}.{key[2]} at speed #{i}"
    return worst, where


def timed(case: dict) -> tuple[float, dict]:
    start = time.perf_counter()
    document = run_sweep(parse_case(case))
    return time.perf_counter() - start, document


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, no finite-element comparison")
    args = parser.parse_args()

    cold, document = timed(bench_case())
    warm = min(timed(bench_case())[0] for _ in range(1 if args.quick else 3))
    n_speeds = len(document["speeds"])
    steps = sum(sum(b["solver"]["time_steps"]) for b in document["per_train"].values())
    print(f"HSLM-A1…A10 envelope, modal path, {n_speeds} speeds × 10 trains, {steps} time steps in all "
          f"(Δt ≤ 1 ms, l = 1 m): {warm:.2f} s warm, {cold:.2f} s cold (first run in this process)")

    base = peaks(document)
    dt_half, dt_where = largest_change(peaks(timed(bench_case(dt=5e-4))[1]), base)
    l_half, l_where = largest_change(peaks(timed(bench_case(l=0.5))[1]), base)
    print(f"convergence: halving Δt changes a peak by at most {100 * dt_half:.3f} % ({dt_where}); "
          f"halving l by at most {100 * l_half:.3f} % ({l_where})")

    fe = []
    if not args.quick:  # the modal path against finite elements on a converged mesh, a few speeds
        for train, kmh in (("HSLM-A1", 200.0), ("HSLM-A4", 300.0), ("HSLM-A10", 380.0)):
            row = {"train": train, "speed_kmh": kmh}
            for solution, l, dt in (("modal", 1.0, 1e-3), ("finite_element", 0.5, 2.5e-4)):
                case = bench_case(l, dt, solution, (kmh, kmh, 5.0), [train])
                del case["trains"]
                case["train"] = {"library": train}
                r = solve_speed(build_model(parse_case(case)), kmh * KMH)["monitors"]["midspan"]
                row[solution] = {f"{q}.{s}": r[q][s] for q, s in PEAKS}
            row["largest_difference"] = max(abs(row["modal"][k] / row["finite_element"][k] - 1) for k in row["modal"])
            fe.append(row)
            print(f"modal vs finite elements, {train} at {kmh:g} km/h: peaks within "
                  f"{100 * row['largest_difference']:.2f} %")

    env = document["monitors"]["midspan"]
    speeds = document["speeds"]
    for q, s in PEAKS:
        values = env[q][s]
        i = max(range(n_speeds), key=lambda k: values[k])
        train = env[q]["governing_train"][s][i]
        print(f"envelope {q}.{s}: {values[i]:.4g} at {speeds[i] / KMH:.0f} km/h ({train})")

    out = ROOT / "bench" / "results" / "bench_hslm.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({
        "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count()},
        "EI": EI, "speeds": n_speeds, "time_steps": steps, "wall_warm_s": warm, "wall_cold_s": cold,
        "convergence": {"dt_half": dt_half, "l_half": l_half}, "modal_vs_fe": fe,
        "envelope": {f"{q}.{s}": env[q][s] for q, s in PEAKS},
    }, indent=1) + "\n")


if __name__ == "__main__":
    main()
