"""Results of the shipped examples, this source tree against a baseline tree: a change for speed changes no result.

Run:  python bench/compare_examples.py --baseline DIR [--workers 2] [--only NAME ...] [--no-write]

Runs ``ttbi sweep`` on every shipped case (examples/cases/*.json, examples/checks/*.json,
bench/cases/*.json) from this tree and from ``DIR`` (another checkout of the project, e.g.
``git archive main | tar -x -C DIR``), and compares the two results documents number by number: each
list of numbers (a quantity over the speeds) by max |a − b| / max |b| over the list, each single number
by |a − b| / |b|.  Any other difference (a string, a key, a null) is listed.  Writes the largest relative
difference per case to bench/results/compare_examples.json (``--only``: the cases whose file name contains
one of the NAMEs, merged into the cases already there).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = sorted([*ROOT.glob("examples/cases/*.json"), *ROOT.glob("examples/checks/*.json"),
                *ROOT.glob("bench/cases/*.json")])
RESULTS = ROOT / "bench" / "results" / "compare_examples.json"
#: Fields that describe the run, not its results.
RUN_FIELDS = {"version", "created_at", "implementation"}


def sweep(tree: Path, case: Path, out: Path, workers: int) -> dict:
    """The results document of ``ttbi sweep CASE`` run from source tree ``tree``."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    proc = subprocess.run([sys.executable, "-m", "ttbi.cli", "sweep", str(case), "--out", str(out),
                           "--workers", str(workers)], cwd=tree, env=env, capture_output=True, text=True)
    if proc.returncode:
        raise RuntimeError(f"ttbi sweep {case} failed in {tree}:\n{proc.stderr}")
    return json.loads((out / "results.json").read_text())


def differences(a, b, where: str = "$") -> tuple[float, str, list[str]]:
    """(largest relative difference, where, other differences) between two JSON values."""
    if isinstance(a, dict) and isinstance(b, dict):
        worst, at, other = 0.0, "", []
        for key in sorted(set(a) | set(b)):
            if key in RUN_FIELDS:
                continue
            if key not in a or key not in b:
                other.append(f"{where}.{key}: only in {'this' if key in a else 'baseline'}")
                continue
            w, p, o = differences(a[key], b[key], f"{where}.{key}")
            other += o
            if w > worst:
                worst, at = w, p
        return worst, at, other
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b) and a and all(
            _number(x) and _number(y) for x, y in zip(a, b)):
        scale = max(abs(y) for y in b)
        worst = max(abs(x - y) for x, y in zip(a, b)) / scale if scale else float(a != b)
        return worst, where, []
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        worst, at, other = 0.0, "", []
        for i, (x, y) in enumerate(zip(a, b)):
            w, p, o = differences(x, y, f"{where}[{i}]")
            other += o
            if w > worst:
                worst, at = w, p
        return worst, at, other
    if _number(a) and _number(b):
        return (abs(a - b) / abs(b) if b else float(a != b)), where, []
    return 0.0, "", ([] if a == b else [f"{where}: {a!r} != {b!r}"])


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, required=True, help="another source tree of the project")
    parser.add_argument("--workers", type=int, default=2, help="ttbi sweep --workers (default 2)")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="only the cases whose file name contains a NAME")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()
    cases = [c for c in CASES if not args.only or any(n in c.name for n in args.only)]
    report = json.loads(RESULTS.read_text()) if args.only and RESULTS.exists() else {"cases": {}}
    report["baseline"] = str(args.baseline)
    with tempfile.TemporaryDirectory() as tmp:
        for case in cases:
            name = case.relative_to(ROOT).as_posix()
            this = sweep(ROOT, case, Path(tmp) / "this" / case.stem, args.workers)
            base = sweep(args.baseline.resolve(), case, Path(tmp) / "base" / case.stem, args.workers)
            worst, where, other = differences(this, base)
            report["cases"][name] = {"largest_relative_difference": worst, "at": where, "other_differences": other}
            print(f"{name}: largest relative difference {worst:.2e} at {where}"
                  + (f"; {len(other)} other differences: {other[:3]}" if other else ""))
    report["largest"] = max(c["largest_relative_difference"] for c in report["cases"].values())
    print(f"largest over all cases: {report['largest']:.2e}")
    if not args.no_write:
        RESULTS.parent.mkdir(exist_ok=True)
        RESULTS.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
