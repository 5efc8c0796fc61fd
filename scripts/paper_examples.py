"""Lou, Yu & Zeng (2007): the verification case (Figs. 3–4) and Examples 1–3 (Figs. 6–27).

Runs the shipped cases in ``examples/cases/`` (verification: 101 speeds; each
example: 96 speeds, 10–200 m/s), draws the paper's comparisons with
:mod:`solver.post.plots` into ``docs/figures/`` (PNG, dpi 100) and prints the
numbers that ``docs/paper-examples.md`` quotes (peak values and their speeds,
ratios between the cases, the DMF peaks of the verification case against
v_res = 95.82/n m/s).

    python scripts/paper_examples.py [--workers 2] [--results DIR [--reuse]] [--figures docs/figures]

The tables and runners are importable (``run_cases``, ``findings``); the
plotting sits under ``if __name__ == "__main__":``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver import build_model, load_case, run_sweep, solve_history  # noqa: E402

CASES_DIR = ROOT / "examples" / "cases"
#: Markers of the generated tables in docs/paper-examples.md.
BEGIN = "<!-- tables from scripts/paper_examples.py: begin -->"
END = "<!-- tables from scripts/paper_examples.py: end -->"

#: Short key → case file stem.
CASES = {
    "verification": "lou2007-verification",
    "ex1-full": "lou2007-ex1-full",
    "ex1-half": "lou2007-ex1-half",
    "ex2-simple": "lou2007-ex2-simple-spans",
    "ex3-0.00": "lou2007-ex3-damping-0.00",
    "ex3-0.02": "lou2007-ex3-damping-0.02",
    "ex3-0.04": "lou2007-ex3-damping-0.04",
}

#: Verification case (paper Sect. 4): resonance v_res = 95.82/n and cancellation v_can = 260.96/(2n̄ − 1) [m/s].
V_RES = 95.82
V_CAN = 260.96

#: Paper figures of each example: (figure number, monitor(s), quantity, statistic, what).
#: Two monitors: the trailing (vehicle −1) and the leading (vehicle 0) car body, side by side.
RESPONSES = [
    ("bridge_mid", "displacement", "max", "maximum vertical displacement, bridge midpoint"),
    ("bridge_mid", "acceleration", "max_abs", "maximum vertical acceleration, bridge midpoint"),
    ("bridge_mid", "moment", "max", "maximum bending moment, bridge midpoint"),
    ("rail_mid", "displacement", "max", "maximum vertical displacement, rail midpoint"),
    ("rail_mid", "acceleration", "max_abs", "maximum vertical acceleration, rail midpoint"),
    ("rail_mid", "moment", "max", "maximum bending moment, rail midpoint"),
]
CAR = {
    "rear": (("car_last_rear", "car_first_rear"), "car body above the rear bogie"),
    "front": (("car_last_front", "car_first_front"), "car body above the front bogie"),
    "cg": (("car_last_cg", "car_first_cg"), "car-body centre of gravity"),
}

#: The paper's three comparisons: cases (key, legend label), and figure numbers of RESPONSES, then the car body.
COMPARISONS = {
    "ex1": {
        "title": "Example 1, vehicle model",
        "cases": [("ex1-full", "whole vehicle (full)"), ("ex1-half", "two half vehicles (half)")],
        "figures": list(zip(range(6, 12), RESPONSES)) + [(12, "rear"), (13, "front")],
    },
    "ex2": {
        "title": "Example 2, bridge model",
        "cases": [("ex1-full", "3-span continuous 3 × 30 m"), ("ex2-simple", "3 simply supported 30 m spans")],
        "figures": list(zip(range(14, 20), RESPONSES)) + [(20, "cg")],
    },
    "ex3": {
        "title": "Example 3, bridge damping",
        "cases": [("ex3-0.00", "ζ_b = 0"), ("ex3-0.02", "ζ_b = 0.02"), ("ex3-0.04", "ζ_b = 0.04")],
        "figures": list(zip(range(21, 27), RESPONSES)) + [(27, "cg")],
    },
}


def run_cases(keys=None, workers: int = 2, results_dir: Path | None = None, reuse: bool = False,
              log=print) -> dict[str, dict]:
    """Results documents of the cases ``keys`` (default all of :data:`CASES`).

    With ``results_dir`` each document is saved as ``<key>.json``; with ``reuse`` as well,
    a saved one is read instead of solving again.
    """
    documents = {}
    for key in keys or CASES:
        saved = results_dir / f"{key}.json" if results_dir else None
        if reuse and saved and saved.exists():
            documents[key] = json.loads(saved.read_text())
            log(f"{key}: read {saved}")
            continue
        case = load_case(str(CASES_DIR / f"{CASES[key]}.json"))
        start = time.perf_counter()
        documents[key] = run_sweep(case, workers=workers)
        log(f"{key}: {len(documents[key]['speeds'])} speeds in {time.perf_counter() - start:.1f} s")
        if saved:
            saved.parent.mkdir(parents=True, exist_ok=True)
            saved.write_text(json.dumps(documents[key], allow_nan=False))
    return documents


def series(document: dict, monitor: str, quantity: str, stat: str) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in document["monitors"][monitor][quantity][stat]], float)


def peak(document: dict, monitor: str, quantity: str, stat: str) -> tuple[float, float]:
    """(largest value over the sweep, its speed [m/s])."""
    y = series(document, monitor, quantity, stat)
    i = int(np.nanargmax(y))
    return float(y[i]), float(document["speeds"][i])


def local_peaks(speeds, values, half_window: float = 3.0) -> list[tuple[float, float]]:
    """(speed, value) of every point that is the largest within ±``half_window`` m/s, highest first."""
    speeds, values = np.asarray(speeds, float), np.asarray(values, float)
    out = []
    for i, (v, y) in enumerate(zip(speeds, values)):
        near = np.abs(speeds - v) <= half_window
        if y >= values[near].max() and 0 < i < len(speeds) - 1:
            out.append((float(v), float(y)))
    return sorted(out, key=lambda p: -p[1])


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def verification_findings(document: dict) -> str:
    """Markdown: DMF peaks of the verification case against v_res = 95.82/n and v_can = 260.96/(2n̄−1)."""
    lines = ["### Verification case (Figs. 3–4)", "",
             "| DMF | largest (speed) | local peaks, speed: DMF (±3 m/s window) | DMF at 32 m/s; 26 and 38 m/s |",
             "|---|---|---|---|"]
    speeds = document["speeds"]
    for quantity in ("displacement", "moment"):
        dmf = series(document, "bridge_mid", quantity, "dmf")
        value, at = peak(document, "bridge_mid", quantity, "dmf")
        peaks = ", ".join(f"{v:g}: {y:.3f}" for v, y in sorted(local_peaks(speeds, dmf)[:6]))
        at32 = {s: dmf[speeds.index(s)] for s in (26.0, 32.0, 38.0) if s in speeds}
        lines.append(f"| {quantity} | {value:.3f} ({at:g} m/s) | {peaks} | "
                     + "; ".join(f"{at32[s]:.3f}" for s in at32) + " |")
    static = document["monitors"]["bridge_mid"]
    lines += ["", f"Static reference: displacement {static['displacement']['static_max']:.5g} m, moment "
              f"{static['moment']['static_max']:.5g} N m; ω1 = {document['bridge_modes'][0]['omega'][0]:.4f} rad/s.",
              "v_res = 95.82/n: " + ", ".join(f"{V_RES / n:.2f}" for n in range(1, 6))
              + " m/s; v_can = 260.96/(2n̄−1): " + ", ".join(f"{V_CAN / (2 * n - 1):.2f}" for n in range(1, 8))
              + " m/s."]
    return "\n".join(lines)


def comparison_rows(documents: dict, comparison: dict) -> list[str]:
    """Markdown rows: per figure, each case's peak (its speed) and, for the other cases, the ratio of
    their peak to the first case's and the median [range] of the speed-by-speed ratio."""
    keys = [k for k, _ in comparison["cases"]]
    rows = []
    for number, what in comparison["figures"]:
        items = [what[:3]] if isinstance(what, tuple) else [(m, "acceleration", "max_abs") for m in CAR[what][0]]
        for monitor, quantity, stat in items:
            ref = series(documents[keys[0]], monitor, quantity, stat)
            cells = []
            for key in keys:
                value, at = peak(documents[key], monitor, quantity, stat)
                cells.append(f"{_fmt(value)} ({at:g})")
                if key != keys[0]:
                    ratio = series(documents[key], monitor, quantity, stat) / ref
                    cells.append(f"×{value / np.nanmax(ref):.3f}; {np.nanmedian(ratio):.3f} "
                                 f"[{np.nanmin(ratio):.2f}, {np.nanmax(ratio):.2f}]")
            unit = documents[keys[0]]["monitors"][monitor][quantity]["unit"]
            rows.append(f"| {number} | {monitor} {quantity} [{unit}] | " + " | ".join(cells) + " |")
    return rows


def _header(comparison: dict) -> list[str]:
    first, *others = [label for _, label in comparison["cases"]]
    cols = [first] + [c for label in others for c in (label, f"{label} / {first}: peaks; curve median [min, max]")]
    return ["| Fig. | response | " + " | ".join(cols) + " |", "|---|---|" + "---|" * len(cols)]


def _away_worker(args):
    key, speed, margin = args
    model = _away_model(key)
    history = solve_history(model, speed)
    offset, n = model.vehicles.offset, model.case.single_train.n_vehicles
    x_lead = speed * history.time + 0.5 * model.case.analysis.acceleration * history.time ** 2
    out = {}
    for point in model.monitors:
        if point.on != "vehicle":
            continue
        j = point.vehicle % n  # wheels 4j..4j+3, rear to front
        rear, front = x_lead + offset[4 * j], x_lead + offset[4 * j + 3]
        away = (rear >= margin) & (front <= model.running_length - margin)
        a = np.abs(history.monitors[point.name]["acceleration"])
        out[point.name] = float(a[away].max()) if away.any() else None
    return speed, out


_AWAY_MODELS: dict = {}


def _away_model(key: str):
    if key not in _AWAY_MODELS:
        _AWAY_MODELS[key] = build_model(load_case(str(CASES_DIR / f"{CASES[key]}.json")))
    return _AWAY_MODELS[key]


def car_accelerations_away_from_ends(document: dict, key: str, margin: float = 3.0, workers: int = 2) -> dict:
    """A copy of ``document`` whose vehicle monitors' max |a| leave out the instants when one of that
    vehicle's wheels is within ``margin`` [m] of a rail end (or the vehicle is not wholly on the track).

    At the rail ends the wheel, forced to follow the rail, passes from the rail's slope at the pinned end
    to rigid, flat ground: a kink that the wheel takes as an impulse (a boundary effect of the finite track,
    strongest at high speed).  The copy shows the car-body response to the track and bridges alone.
    """
    from concurrent.futures import ProcessPoolExecutor

    jobs = [(key, s, margin) for s in document["speeds"]]
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            results = dict(pool.map(_away_worker, jobs, chunksize=8))
    else:
        results = dict(map(_away_worker, jobs))
    copy = json.loads(json.dumps(document))
    for name, entry in copy["monitors"].items():
        if entry.get("on") == "vehicle":
            entry["acceleration"]["max_abs"] = [results[s][name] for s in document["speeds"]]
    copy["case_name"] += f" (car bodies: max |a| away from the rail ends, margin {margin:g} m)"
    return copy


def add_away_documents(documents: dict, results_dir: Path | None = None, reuse: bool = False,
                       workers: int = 2, log=print) -> None:
    """Add ``"<key>:away"`` (:func:`car_accelerations_away_from_ends`) for every example case in ``documents``."""
    for key in [k for k in documents if k != "verification" and ":" not in k]:
        saved = results_dir / f"{key}-away.json" if results_dir else None
        if reuse and saved and saved.exists():
            documents[f"{key}:away"] = json.loads(saved.read_text())
            continue
        start = time.perf_counter()
        documents[f"{key}:away"] = car_accelerations_away_from_ends(documents[key], key, workers=workers)
        log(f"{key}: car bodies away from the rail ends in {time.perf_counter() - start:.1f} s")
        if saved:
            saved.write_text(json.dumps(documents[f"{key}:away"], allow_nan=False))


def findings(documents: dict) -> str:
    """The markdown tables of docs/paper-examples.md, from the results."""
    parts = [verification_findings(documents["verification"])] if "verification" in documents else []
    for comparison in COMPARISONS.values():
        if not all(k in documents for k, _ in comparison["cases"]):
            continue
        head = ["", f"### {comparison['title']}", "",
                "Peak over 10–200 m/s (its speed, m/s); for the other cases the ratio of their peak to the first "
                "case's, and the median [min, max] of the speed-by-speed ratio.", ""]
        parts.append("\n".join(head + _header(comparison) + comparison_rows(documents, comparison)))
        away = {k: documents[f"{k}:away"] for k, _ in comparison["cases"] if f"{k}:away" in documents}
        if len(away) == len(comparison["cases"]):
            car_only = dict(comparison, figures=[f for f in comparison["figures"] if not isinstance(f[1], tuple)])
            parts.append("\n".join(["", "Car bodies, max |a| away from the rail ends (wheels more than 3 m from "
                                    "x = 0 and x = 138 m):", ""] + _header(car_only) + comparison_rows(away, car_only)))
    contact = []
    for key, doc in documents.items():
        if key.endswith(":away"):
            continue
        force = np.array([np.nan if v is None else v for v in doc["contact"]["min_force"]], float)
        lifted = [s for s, f in zip(doc["speeds"], force) if f < 0]
        where = f"{len(lifted)}: {lifted[0]:g}–{lifted[-1]:g}" if lifted else "0"
        contact.append(f"| {key} | {np.nanmin(force):.4g} | {where} |")
    parts.append("\n".join(["", "### Smallest wheel–rail contact force", "",
                            "| case | min over the sweep [N] | speeds with a negative force |", "|---|---|---|"]
                           + contact))
    return "\n".join(parts) + "\n"


if __name__ == "__main__":
    import argparse

    from matplotlib.figure import Figure

    from solver.post import plots

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--results", type=Path, help="save the results documents here (<key>.json)")
    parser.add_argument("--reuse", action="store_true", help="read saved results documents instead of solving")
    parser.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    parser.add_argument("--dpi", type=float, default=100)
    parser.add_argument("--doc", type=Path, default=ROOT / "docs" / "paper-examples.md",
                        help=f"replace the tables between {BEGIN!r} and {END!r} in this file")
    args = parser.parse_args()

    documents = run_cases(workers=args.workers, results_dir=args.results, reuse=args.reuse)
    add_away_documents(documents, args.results, args.reuse, args.workers)
    args.figures.mkdir(parents=True, exist_ok=True)

    def save(fig: Figure, name: str) -> None:
        path = args.figures / f"{name}.png"
        path.write_bytes(plots.figure_bytes(fig, "png", dpi=args.dpi))
        print(f"wrote {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")

    def mark_resonances(ax) -> None:
        """Dotted: v_res = 95.82/n; dash-dotted: v_can = 260.96/(2n̄−1) (within the plotted speeds)."""
        lo, hi = ax.get_xlim()
        for n in range(1, 5):
            v = V_RES / n
            if lo < v < hi:
                ax.axvline(v, color="tab:red", linewidth=0.8, linestyle=":")
                ax.text(v, 0.98 - 0.06 * (n % 2 == 0), f" v_res/{n}" if n > 1 else " v_res",
                        transform=ax.get_xaxis_transform(), color="tab:red", fontsize=7, va="top")
        for n in range(2, 5):
            v = V_CAN / (2 * n - 1)
            if lo < v < hi:
                ax.axvline(v, color="tab:green", linewidth=0.8, linestyle="-.")
                ax.text(v, 0.02, f" v_can,{n}", transform=ax.get_xaxis_transform(), color="tab:green", fontsize=7)

    verification = documents["verification"]
    for number, quantity in ((3, "displacement"), (4, "moment")):
        ax = plots.plot_dmf(verification, "bridge_mid", quantity)
        ax.set_title(f"Fig. {number}: DMF of the midspan {quantity}, 5 vehicles, 32 m simply supported bridge\n"
                     f"dotted: v_res = 95.82/n m/s; dash-dotted: v_can = 260.96/(2n̄ − 1) m/s", fontsize=9)
        mark_resonances(ax)
        save(ax.figure, f"fig{number:02d}-verification-{quantity}-dmf")

    for key, comparison in COMPARISONS.items():
        docs = [documents[k] for k, _ in comparison["cases"]]
        labels = [label for _, label in comparison["cases"]]
        for number, what in comparison["figures"]:
            if isinstance(what, tuple):
                monitor, quantity, stat, words = what
                ax = plots.plot_compare(docs, monitor, quantity, stat, labels=labels,
                                        title=f"Fig. {number} ({comparison['title']}): {words}")
                save(ax.figure, f"fig{number:02d}-{key}-{monitor.split('_')[0]}-{quantity}")
                continue
            monitors, words = CAR[what]
            for suffix, source, note in (("", docs, "all instants"),
                                         ("-away-from-ends", [documents[f"{k}:away"] for k, _ in comparison["cases"]],
                                          "wheels > 3 m from the rail ends")):
                fig = Figure(figsize=(10.0, 4.0), layout="constrained")
                for ax, monitor, which in zip(fig.subplots(1, 2, sharey=True), monitors, ("trailing", "leading")):
                    plots.plot_compare(source, monitor, "acceleration", "max_abs", ax=ax, labels=labels,
                                       title=f"Fig. {number} ({comparison['title']}): max |a|, {words}\n"
                                             f"{which} vehicle ({monitor}), {note}")
                save(fig, f"fig{number:02d}-{key}-car-{what}-acceleration{suffix}")

    tables = findings(documents)
    print()
    print(tables)
    if args.doc.exists() and BEGIN in (text := args.doc.read_text()) and END in text:
        head, rest = text.split(BEGIN, 1)
        args.doc.write_text(head + BEGIN + "\n" + tables + END + rest.split(END, 1)[1])
        print(f"updated the tables in {args.doc}")
