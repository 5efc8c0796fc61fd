"""Example 1 with the default model (Hertz contact, the rail continued, the rail mesh and time step of the rules)
against itself refined: Δt/4 (4× the steps) and the deck and rail elements halved, at 60, 104 and 150 m/s; and
beside the paper preset (issue 9, item 8).  Prints a table and writes bench/results/vehicle_convergence.json.

    python scripts/vehicle_convergence.py [--speeds 60,104,150]
    python scripts/vehicle_convergence.py --approaches 24,48,96 [--speeds 104]
    python scripts/vehicle_convergence.py --uniform [--speeds 50,100,150,200]
    python scripts/vehicle_convergence.py --steps-scan [--speeds 10,20,30,…]

The second form checks that the results over the bridges do not depend on the approach length (issue 9,
item 1): Example 1 with the default model and both approaches of each length, the change of every peak
against the longest (bench/results/vehicle_approaches.json).  The third runs Example 1 (five vehicles, full
and half) with the deck 1000× stiffer, a uniform track: the largest |R/P − 1| of every raw contact force on
the modelled track and the car bodies' max |a| (bench/results/vehicle_uniform.json; physics: R = P, a = 0).
The fourth runs the default rule (4 steps per rail element) and 3 steps per element against the default's Δt/4
at each speed: the largest change of each group (bench/results/vehicle_convergence_speeds.json).

Quantities: bridge and rail displacement and moment at midspan (max |·|), the deck's acceleration (raw, and
filtered as its check reads it), car-body accelerations (max |a| of every car-body monitor), contact force over
the bridges (max and min, as a change in % of P).  Each speed solves
a model with ≈ 3800 DOF over ≈ 5000 steps (base), 20 000 (Δt/4) or ≈ 10 000 with twice the DOF (l/2): about
a minute a speed on an idle core; memory ≈ 0.5 GB at the finest (the table of A_ss0⁻¹ rows at l/2).
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

from solver import build_model, parse_case, solve_speed  # noqa: E402
from solver.case.size import rail_element_length  # noqa: E402
from solver.sweep import time_grid  # noqa: E402

CASE = ROOT / "examples" / "cases" / "lou2007-ex1-full.json"
TOLERANCE = {"bridge": 0.5, "rail": 1.0, "car": 3.0, "contact": 3.0}  # % (contact: % of P)


def variants(speed: float) -> dict[str, dict]:
    paper = json.loads(CASE.read_text())
    paper.pop("$schema", None)
    base = copy.deepcopy(paper)
    base.pop("preset")
    n = time_grid(build_model(parse_case(base)), speed).n_passage
    fine_time = copy.deepcopy(base)
    fine_time["analysis"].update(time_steps=4 * n, force_time_steps=True)
    fine_mesh = copy.deepcopy(base)
    fine_mesh["mesh"] = {"element_length": base["mesh"]["element_length"] / 2,
                         "rail_element_length": rail_element_length(parse_case(base)) / 2}
    return {"paper": paper, "default": base, "dt/4": fine_time, "l/2": fine_mesh}


def with_approach(case: dict, length: float) -> dict:
    """Example 1 with both approaches ``length`` [m] long (the deck and rail monitors moved with the bridge)."""
    out = copy.deepcopy(case)
    shift = length - out["track"]["left_approach"]
    out["track"]["left_approach"] = out["track"]["right_approach"] = length
    out["monitors"] = [dict(m, x=m["x"] + shift) if m["on"] != "vehicle" else m for m in out["monitors"]]
    return out


def approaches(speeds: list[float], lengths: list[float]) -> dict:
    """Peaks at each approach length and their change [%, contact in % of P] against the longest."""
    base = json.loads(CASE.read_text())
    base.pop("$schema", None)
    base.pop("preset")
    report: dict = {"speeds": speeds, "approaches_m": lengths, "runs": {}}
    for v in speeds:
        runs = {}
        for length in lengths:
            model = build_model(parse_case(with_approach(base, length)))
            runs[str(length)] = {"quantities": quantities(solve_speed(model, v)), "n_dof": model.n_dof}
            print(f"{v:g} m/s, approaches {length:g} m: {model.n_dof} DOF", file=sys.stderr, flush=True)
        P = float(model.vehicles.load.max())
        ref = runs[str(lengths[-1])]["quantities"]
        for length in lengths[:-1]:
            q = runs[str(length)]["quantities"]
            runs[str(length)]["change_percent"] = {k: change(k, q[k], ref[k], P) for k in ref}
        report["runs"][str(v)] = runs
        print(f"\n{v:g} m/s: change against approaches of {lengths[-1]:g} m [%, contact in % of P]")
        print("| quantity | " + " | ".join(f"{length:g} m" for length in lengths[:-1]) + " |")
        print("|---|" + "---|" * (len(lengths) - 1))
        for k in ref:
            print(f"| {k} | " + " | ".join(f"{runs[str(length)]['change_percent'][k]:+.2f}"
                                          for length in lengths[:-1]) + " |")
    return report


def uniform(speeds: list[float]) -> dict:
    """Example 1 on a uniform track (the deck 1000× stiffer), full and half vehicles: contact and car body."""
    from solver.sweep import solve_history

    base = json.loads(CASE.read_text())
    base.pop("$schema", None)
    base.pop("preset")
    base["bridges"][0]["E"] *= 1000
    report: dict = {"speeds": speeds, "runs": {}}
    print("| vehicle | speed [m/s] | max \\|R/P − 1\\| | car body max \\|a\\| [m/s²] |\n|---|---|---|---|")
    for vehicle in ("full", "half"):
        case = copy.deepcopy(base)
        case["vehicle"]["model"] = vehicle
        model = build_model(parse_case(case))
        for v in speeds:
            h = solve_history(model, v)
            error = float(np.nanmax(np.abs(h.contact / model.vehicles.load[None, :] - 1)))
            car = max(float(np.max(np.abs(s["acceleration"]))) for k, s in h.monitors.items() if k.startswith("car"))
            report["runs"][f"{vehicle}/{v:g}"] = {"contact_error": error, "car_body_acceleration": car}
            print(f"| {vehicle} | {v:g} | {100 * error:.2f} % | {car:.4f} |", flush=True)
    return report


def steps_scan(speeds: list[float]) -> dict:
    """Each peak with 4 and 3 steps per rail element and its change against the default rule's Δt/4, and the
    largest change of each group (bridge: the deck's displacement, moment and filtered acceleration; rail; car
    body; contact in % of P)."""
    import solver.case.size as size

    base = json.loads(CASE.read_text())
    base.pop("$schema", None)
    base.pop("preset")
    default = size.STEPS_PER_ELEMENT
    groups = {"bridge": ("bridge_mid displacement", "bridge_mid moment", "bridge_mid filtered acceleration"),
              "rail": ("rail_mid",), "car": ("car",), "contact": ("contact",)}
    report: dict = {"speeds": speeds, "tolerance_percent": TOLERANCE, "groups": groups, "runs": {}}
    print("| speed [m/s] | steps per element | time steps | " + " | ".join(groups) + " |")
    print("|---|---|---|" + "---|" * len(groups))
    for v in speeds:
        n = time_grid(build_model(parse_case(base)), v).n_passage
        fine = copy.deepcopy(base)
        fine["analysis"].update(time_steps=4 * n, force_time_steps=True)
        ref = quantities(solve_speed(build_model(parse_case(fine)), v))
        report["runs"][f"{v:g}/dt4"] = {"quantities": ref}
        for steps in (default, 3):
            size.STEPS_PER_ELEMENT = steps
            try:
                model = build_model(parse_case(base))
                result = solve_speed(model, v)
            finally:
                size.STEPS_PER_ELEMENT = default
            q, P = quantities(result), float(model.vehicles.load.max())
            ch = {k: change(k, q[k], ref[k], P) for k in ref}
            largest = {g: max(abs(c) for k, c in ch.items() if k.startswith(names)) for g, names in groups.items()}
            report["runs"][f"{v:g}/{steps}"] = {"time_steps": result["time_steps"], "quantities": q,
                                                "change_percent": ch, **largest}
            print(f"| {v:g} | {steps} | {result['time_steps']} | " + " | ".join(f"{largest[g]:.2f}" for g in groups)
                  + " |", flush=True)
    return report


def quantities(result: dict) -> dict[str, float]:
    m = result["monitors"]
    out = {}
    for name in ("bridge_mid", "rail_mid"):
        out[f"{name} displacement"] = max(abs(v) for v in m[name]["displacement"].values())
        out[f"{name} moment"] = max(abs(v) for v in m[name]["moment"].values())
    out["bridge_mid acceleration"] = m["bridge_mid"]["acceleration"]["max_abs"]
    out["bridge_mid filtered acceleration"] = m["bridge_mid"]["acceleration"]["filtered_max_abs"]
    for name, block in m.items():
        if name.startswith("car"):
            out[f"{name} acceleration"] = block["acceleration"]["max_abs"]
    out["contact max"], out["contact min"] = result["contact"]["max"], result["contact"]["min"]
    return out


def change(q: str, value: float, reference: float, P: float) -> float:
    """Relative change in % (of P for contact forces)."""
    if q.startswith("contact"):
        return 100 * (value - reference) / P
    return 100 * (value - reference) / abs(reference)


def write(report: dict, name: str) -> int:
    """``report`` into bench/results/``name``."""
    out = ROOT / "bench" / "results" / name
    out.write_text(json.dumps(report, indent=1))
    print(f"\nwrote {out.relative_to(ROOT)}")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", default="60,104,150")
    parser.add_argument("--uniform", action="store_true", help="the uniform-track check (deck 1000× stiffer)")
    parser.add_argument("--approaches", help="approach lengths [m], e.g. 24,48,96: the approach-length check")
    parser.add_argument("--steps-scan", action="store_true", help="4 and 3 steps per rail element against Δt/4")
    args = parser.parse_args()
    speeds = [float(s) for s in args.speeds.split(",")]
    if args.steps_scan:
        return write(steps_scan(speeds), "vehicle_convergence_speeds.json")
    if args.uniform:
        return write(uniform(speeds), "vehicle_uniform.json")
    if args.approaches:
        return write(approaches(speeds, [float(a) for a in args.approaches.split(",")]), "vehicle_approaches.json")
    report = {"speeds": speeds, "tolerance_percent": TOLERANCE, "runs": {}}
    for v in speeds:
        runs = {}
        for label, case in variants(v).items():
            start = time.perf_counter()
            model = build_model(parse_case(case))
            result = solve_speed(model, v)
            runs[label] = {"quantities": quantities(result), "n_dof": model.n_dof, "time_steps": result["time_steps"],
                           "seconds": time.perf_counter() - start}
            print(f"{v:g} m/s {label}: {model.n_dof} DOF, {result['time_steps']} steps, "
                  f"{runs[label]['seconds']:.1f} s", file=sys.stderr, flush=True)
        P = float(model.vehicles.load.max())
        base = runs["default"]["quantities"]
        for label in ("paper", "dt/4", "l/2"):
            runs[label]["change_percent"] = {q: change(q, runs[label]["quantities"][q], base[q], P) for q in base}
        report["runs"][str(v)] = runs
        print(f"\n{v:g} m/s: change of the default model's peaks [%, contact in % of P]")
        print("| quantity | default | Δt/4 | l/2 | paper preset |\n|---|---|---|---|---|")
        for q in base:
            print(f"| {q} | {base[q]:.5g} | " + " | ".join(f"{runs[k]['change_percent'][q]:+.2f}"
                                                      for k in ("dt/4", "l/2", "paper")) + " |")
    return write(report, "vehicle_convergence.json")


if __name__ == "__main__":
    sys.exit(main())
