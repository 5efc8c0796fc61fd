"""Solver benchmark: the Example 1 sweep, production vs direct path, and cost growth.

Run:  python bench/bench_sweep.py [--quick]

Prints (and writes to bench/results/bench_sweep.json):
* the CPU model, DOF and wheel counts;
* wall time of the whole Example 1 sweep (96 speeds × 2000 steps) as a whole
  process, ``ttbi sweep CASE --workers 2`` (and ``--workers 1``), with its peak memory;
* time per step of the production and the direct path on the same speeds in
  the same run, and their ratio;
* time per step against DOF count (longer bridges, finer meshes) and against
  the number of wheels.

Figures are ratios within one run where they compare paths: the machine is shared.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

from solver import build_model, parse_case  # noqa: E402
from solver.model.kinematics import Motion  # noqa: E402
from solver.solve.direct import march_direct  # noqa: E402
from solver.solve.integrators import StepRule  # noqa: E402
from solver.solve.woodbury import march_woodbury  # noqa: E402
from solver.sweep import time_grid  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EX1 = ROOT / "examples" / "cases" / "lou2007-ex1-full.json"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def whole_sweep(workers: int) -> dict:
    """Wall time and peak RSS of ``ttbi sweep`` on Example 1 as a fresh process."""
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "ttbi.cli", "sweep", str(EX1), "--out", out,
                               "--workers", str(workers)], capture_output=True, text=True)
        wall = time.perf_counter() - start
        if proc.returncode:
            raise RuntimeError(proc.stderr)
        speeds = len(json.loads(Path(out, "results.json").read_text())["speeds"])
    rss_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {"workers": workers, "wall_s": wall, "speeds": speeds, "peak_rss_mb_any_child": rss_mb}


def per_step(case_dict: dict, path: str, speeds: list[float]) -> float:
    """Best-of time per step [s] of one solution path (time integration only)."""
    case = parse_case(case_dict)
    model = build_model(case)
    march = {"woodbury": march_woodbury, "direct": march_direct}[path]
    best = float("inf")
    for speed in speeds:
        grid = time_grid(model, speed)
        rule = StepRule.from_case(case.analysis.integrator, grid.dt)
        start = time.perf_counter()
        march(model, Motion(speed, 0.0), rule, grid.n_total)
        best = min(best, (time.perf_counter() - start) / grid.n_total)
    return best


def scaled(base: dict, spans: int | None = None, element_length: float | None = None,
           n_vehicles: int | None = None) -> dict:
    d = json.loads(json.dumps(base))
    if spans is not None:
        d["bridges"][0]["spans"] = [30.0] * spans
    if element_length is not None:
        d["mesh"]["element_length"] = element_length
    if n_vehicles is not None:
        d["train"]["n_vehicles"] = n_vehicles
    d.pop("monitors", None)
    d["analysis"]["time_steps"] = 500
    return d


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="skip the cost-growth tables")
    args = parser.parse_args()
    base = json.loads(EX1.read_text())
    model = build_model(parse_case(base))
    report: dict = {"cpu": cpu_model(), "cores": os.cpu_count(), "n_dof": model.n_dof,
                    "n_wheels": model.vehicles.n_wheels}
    print(f"CPU: {report['cpu']} ({report['cores']} cores); Example 1: {model.n_dof} DOF, "
          f"{model.vehicles.n_wheels} wheels")

    per_step(base, "woodbury", [100.0])  # load the compiled kernel once
    prod = per_step(base, "woodbury", [60.0, 100.0, 140.0])
    lit = per_step(base, "direct", [60.0, 100.0, 140.0])
    report["per_step_s"] = {"woodbury": prod, "direct": lit, "ratio": lit / prod}
    print(f"time per step: production {prod * 1e6:.1f} µs, literal {lit * 1e3:.2f} ms, ratio {lit / prod:.0f}×")

    report["whole_sweep"] = [whole_sweep(w) for w in (2, 1)]
    for r in report["whole_sweep"]:
        print(f"ttbi sweep Example 1 --workers {r['workers']}: {r['wall_s']:.2f} s wall "
              f"({r['speeds']} speeds × 2000 steps)")
    print(f"peak RSS of a sweep process: {report['whole_sweep'][-1]['peak_rss_mb_any_child']:.0f} MB")

    if not args.quick:
        report["growth_dof"] = []
        for spans, l in ((1, 1.5), (3, 1.5), (9, 1.5), (27, 1.5), (3, 0.75), (3, 0.375)):
            d = scaled(base, spans=spans, element_length=l)
            n_dof = build_model(parse_case(d)).n_dof
            t = per_step(d, "woodbury", [100.0])
            report["growth_dof"].append({"spans": spans, "element_length": l, "n_dof": n_dof, "per_step_s": t})
            print(f"  {spans:3d} × 30 m, l = {l:5.3f} m: {n_dof:5d} DOF  {t * 1e6:8.1f} µs/step")
        report["growth_wheels"] = []
        for n in (1, 2, 5, 10, 20):
            d = scaled(base, spans=9, n_vehicles=n)
            t = per_step(d, "woodbury", [100.0])
            report["growth_wheels"].append({"n_vehicles": n, "wheels": 4 * n, "per_step_s": t})
            print(f"  {n:3d} vehicles ({4 * n:3d} wheels) on 9 × 30 m: {t * 1e6:8.1f} µs/step")

    out = ROOT / "bench" / "results"
    out.mkdir(exist_ok=True)
    (out / "bench_sweep.json").write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
