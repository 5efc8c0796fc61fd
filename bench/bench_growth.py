"""Cost and memory as the model grows (issue 11, item 4): Example 1 with its continuous bridge made of 3, 27
and 54 spans of 30 m (and longer), at equal time steps, each variant in a fresh process.

    python bench/bench_growth.py [--spans 3,27,54] [--model paper|default] [--steps 2000] [--speed 104]

Per variant: DOF, the Woodbury path's time per step (time integration only, best of 2 runs), the time of
one whole speed (``solve_speed``: factorisation, the table of A_ss0⁻¹ rows, the march, the results) and the
process's peak resident memory.  The ratio column is (time per step / the first variant's) / (DOF / the first
variant's): cost linear in the model keeps it near 1 (target ≤ 1.1).  Writes bench/results/bench_growth.json
(merged by model: the paper preset and the default model keep their own tables).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EX1 = ROOT / "examples" / "cases" / "lou2007-ex1-full.json"
OUT = ROOT / "bench" / "results" / "bench_growth.json"


def variant(spans: int, model: str, steps: int) -> dict:
    """Example 1 with ``spans`` spans of 30 m, its monitors at the first span's middle, ``steps`` steps forced."""
    d = json.loads(EX1.read_text())
    d.pop("$schema", None)
    d["bridges"][0]["spans"] = [30.0] * spans
    d["analysis"]["time_steps"] = steps
    if model == "default":
        d.pop("preset")
        d["analysis"]["force_time_steps"] = True  # equal steps: the variants differ in the model only
    return d


def measure(case: dict, speed: float) -> dict:
    """Run in the child process: the figures of one variant."""
    sys.path.insert(0, str(ROOT))
    from solver import build_model, parse_case, solve_speed
    from solver.model.kinematics import Motion
    from solver.solve.integrators import StepRule
    from solver.solve.woodbury import march_woodbury
    from solver.sweep import time_grid

    parsed = parse_case(case)
    model = build_model(parsed)
    grid = time_grid(model, speed)
    rule = StepRule.from_case(parsed.analysis.integrator, grid.dt)
    per_step = float("inf")
    for _ in range(2):  # the first run loads the compiled kernels
        start = time.perf_counter()
        march_woodbury(model, Motion(speed, 0.0), rule, grid.n_total, pre_steps=grid.n_pre)
        per_step = min(per_step, (time.perf_counter() - start) / (grid.n_total + grid.n_pre))
    start = time.perf_counter()
    solve_speed(model, speed)
    whole = time.perf_counter() - start
    return {"n_dof": model.n_dof, "steps": grid.n_total + grid.n_pre, "per_step_us": per_step * 1e6,
            "speed_s": whole, "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spans", default="3,27,54")
    parser.add_argument("--model", choices=("paper", "default"), default="paper")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--speed", type=float, default=104.0)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(measure(json.loads(args.child), args.speed)))
        return 0
    rows = []
    for spans in (int(s) for s in args.spans.split(",")):
        case = json.dumps(variant(spans, args.model, args.steps))
        run = subprocess.run([sys.executable, __file__, "--child", case, "--speed", str(args.speed)],
                             capture_output=True, text=True)
        if run.returncode:
            raise SystemExit(run.stderr)
        row = {"spans": spans, **json.loads(run.stdout.strip().splitlines()[-1])}
        first = rows[0] if rows else row
        row["ratio"] = (row["per_step_us"] / first["per_step_us"]) / (row["n_dof"] / first["n_dof"])
        rows.append(row)
        print(f"{spans:4d} spans: {row['n_dof']:6d} DOF, {row['per_step_us']:8.1f} µs/step (ratio {row['ratio']:.2f}), "
              f"one speed {row['speed_s']:6.2f} s, peak {row['peak_rss_mb']:6.0f} MB", flush=True)
    report = json.loads(OUT.read_text()) if OUT.exists() else {}
    report[args.model] = {"speed": args.speed, "steps": args.steps, "date": time.strftime("%Y-%m-%d %H:%M"),
                          "rows": rows}
    OUT.write_text(json.dumps(report, indent=1) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
