"""Whole-process benchmark: what a user waits for, against a baseline source tree in the same run.

Run:  python bench/bench_process.py [--baseline DIR] [--repeat 3] [--only NAME ...] [--no-write]

Each command runs as a fresh process (``python -m ttbi.cli ...``) from a source tree: this one and,
with ``--baseline DIR``, another checkout of the project (e.g. ``git archive main | tar -x -C DIR``),
the two interleaved run by run so that both see the same load of a shared machine.  Every command
runs once untimed first in each tree (numba compiles into that tree's ``__pycache__`` once), then
``--repeat`` times; the figures are the median wall time and the median CPU time (user + system, all
threads), with the peak resident memory of the process, from ``wait4``.

Commands (:data:`COMMANDS`):
* ``validate`` — ``ttbi validate`` of Example 1 (examples/cases/lou2007-ex1-full.json);
* ``ex1-w1``, ``ex1-w2`` — ``ttbi sweep`` of Example 1 (96 speeds × 2000 steps, the paper preset) with 1 and 2
  workers;
* ``ex1-defaults-w2`` — the same case with the default model (bench/cases/lou2007-ex1-defaults.json: Hertz
  contact, the rail continued, the rail mesh and time step of the rules), 2 workers;
* ``hslm-w1``, ``hslm-w2`` — ``ttbi sweep`` of bench/cases/hslm-a-20m-envelope.json, the HSLM-A1…A10
  envelope on the 20 m span of bench/bench_hslm.py (one case listing the ten trains, ``"solution": "auto"``,
  57 speeds); ``hslm-1speed`` — the same at one speed (ten trains × 1): what a process costs before its
  speeds (interpreter, imports, numba's set-up and kernel loading, ten models, writing the files).

Writes bench/results/bench_process.json (merged by command: a run with ``--only`` keeps the other
commands' figures).  Compare figures of one run with each other: the machine is shared.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EX1 = ROOT / "examples" / "cases" / "lou2007-ex1-full.json"
HSLM = ROOT / "bench" / "cases" / "hslm-a-20m-envelope.json"
EX1_DEFAULTS = ROOT / "bench" / "cases" / "lou2007-ex1-defaults.json"
RESULTS = ROOT / "bench" / "results" / "bench_process.json"


_SWEEP = ["sweep", "--out", "{out}", "--workers"]
#: Command name → ``ttbi`` arguments (``{out}`` is replaced by a fresh directory per run).
COMMANDS = {
    "validate": ["validate", str(EX1)],
    "ex1-w1": [*_SWEEP, "1", str(EX1)],
    "ex1-w2": [*_SWEEP, "2", str(EX1)],
    "ex1-defaults-w2": [*_SWEEP, "2", str(EX1_DEFAULTS)],
    "hslm-w1": [*_SWEEP, "1", str(HSLM)],
    "hslm-w2": [*_SWEEP, "2", str(HSLM)],
    "hslm-1speed": [*_SWEEP, "1", "--speeds", "50:50:1", str(HSLM)],
}


def run_once(tree: Path, args: list[str]) -> dict:
    """Wall time [s] and peak RSS [MB] of ``python -m ttbi.cli ARGS`` run from source tree ``tree``."""
    with tempfile.TemporaryDirectory() as out:
        argv = [sys.executable, "-m", "ttbi.cli", *(a.replace("{out}", out) for a in args)]
        # Python's own bytecode cache, as a user's shell has it (a sandbox's PYTHONDONTWRITEBYTECODE would make
        # every run compile the project's modules again)
        env = {**{k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}, "PYTHONPATH": str(tree)}
        start = time.perf_counter()
        proc = subprocess.Popen(argv, cwd=tree, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
        proc.returncode = os.waitstatus_to_exitcode(status)
        stderr = proc.stderr.read().decode(errors="replace")
        proc.stderr.close()
        if proc.returncode:
            raise RuntimeError(f"{' '.join(argv)} failed in {tree}:\n{stderr}")
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "max_rss_mb": usage.ru_maxrss / 1024}


def measure(trees: dict[str, Path], argv: list[str], repeat: int) -> dict:
    """Per tree: the median wall time of ``repeat`` runs (interleaved over the trees) and every sample."""
    for tree in trees.values():
        run_once(tree, argv)  # untimed: compiles the kernels of a fresh tree, warms the file cache
    samples: dict[str, list[dict]] = {name: [] for name in trees}
    for _ in range(repeat):
        for name, tree in trees.items():
            samples[name].append(run_once(tree, argv))
    return {name: {"median_s": statistics.median(s["wall_s"] for s in runs),
                   "median_cpu_s": statistics.median(s["cpu_s"] for s in runs),
                   "max_rss_mb": max(s["max_rss_mb"] for s in runs),
                   "samples_s": [round(s["wall_s"], 4) for s in runs]} for name, runs in samples.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="another source tree of the project, run interleaved")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per command and tree (default 3)")
    parser.add_argument("--only", nargs="+", choices=COMMANDS, default=list(COMMANDS), help="commands to run")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()
    trees = {"this": ROOT}
    if args.baseline:
        trees["baseline"] = args.baseline.resolve()
    report = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    report.setdefault("commands", {})
    for name in args.only:
        load = os.getloadavg()[0]
        figures = measure(trees, COMMANDS[name], args.repeat)
        ratio = (figures["this"]["median_s"] / figures["baseline"]["median_s"]) if args.baseline else None
        report["commands"][name] = {"argv": COMMANDS[name], "load_average_before": load, **figures,
                                    "ratio_to_baseline": ratio,
                                    "when": datetime.now(UTC).isoformat(timespec="seconds")}
        line = "  ".join(f"{tree} {f['median_s']:.3f} s (CPU {f['median_cpu_s']:.2f} s, {f['max_rss_mb']:.0f} MB)"
                         for tree, f in figures.items())
        print(f"{name:9s} {line}" + (f"  ratio {ratio:.2f}" if ratio else "") + f"  [load {load:.1f}]", flush=True)
    report["cores"] = os.cpu_count()
    report["baseline"] = str(args.baseline) if args.baseline else None
    if not args.no_write:
        RESULTS.parent.mkdir(exist_ok=True)
        RESULTS.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
