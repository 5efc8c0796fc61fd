"""The ``ttbi`` command line (README, "A sweep on the command line").

Sub-commands, each a ``configure_<name>(parser)`` that declares its arguments
and a ``run_<name>(args) -> int`` that does the work, listed in
:data:`SUBCOMMANDS` (add one there)::

    ttbi validate CASE.json
    ttbi sweep CASE.json --out DIR [--speeds START:STOP:STEP] [--workers N] [--plot] [--xlsx]
    ttbi plot RESULTS.json --out DIR
    ttbi report RESULTS.json --out REPORT.pdf [--case CASE.json]
    ttbi schema case|results
    ttbi study STUDY.json --out DIR [--workers N]
    ttbi api [--host H] [--port P]
    ttbi worker [--concurrency N]

Exit codes: 0 success, 2 bad input (an invalid case, malformed JSON, a missing
file, a bad ``--speeds``), each problem printed to stderr as one line
``<json path>: <message>`` without a traceback; 1 when the output cannot be
written.  Progress and messages go to stderr, results to files, one-line
summaries to stdout.

``validate``, ``sweep``, ``plot`` and ``study`` need only the base install
(``pip install ttbi``); ``api`` and ``worker`` need the service extras and,
without them, say so in one line and exit 2.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

from ttbi.progress import ProgressBar

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
#: Modules of the ``service`` extra that ``ttbi api`` and ``ttbi worker`` import.
SERVICE_MODULES = ("fastapi", "uvicorn", "pydantic_settings", "sqlalchemy", "celery", "redis")


class InputError(Exception):
    """Bad input: ``errors`` are ``(path, message)`` pairs, printed one a line."""

    def __init__(self, errors: list[tuple[str, str]]):
        self.errors = errors
        super().__init__("; ".join(f"{p}: {m}" for p, m in errors))


def _report(error: InputError, what: str) -> int:
    print(f"ttbi: {what}: {len(error.errors)} problem{'s' if len(error.errors) != 1 else ''}", file=sys.stderr)
    for path, message in error.errors:
        print(f"{path}: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _read_bytes(path: str) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise InputError([("$", f"cannot read {path!r}: {exc.strerror or exc}")]) from None


def read_case(path: str, speeds: str | None = None):
    """Validate the case file at ``path`` (with the speed range replaced by ``speeds``, if given).

    Raises
    ------
    InputError
        With the JSON path and message of every problem.
    """
    from solver import CaseError, parse_case

    data = _read_bytes(path)
    try:
        case = parse_case(data)
    except CaseError as exc:
        raise InputError([(e["path"], e["msg"]) for e in exc.errors]) from None
    if speeds is None:
        return case
    start, stop, step = parse_speeds(speeds)
    document = case.model_dump(mode="json")
    document["analysis"]["speeds"] = {"start": start, "stop": stop, "step": step}
    try:
        return parse_case(document)
    except CaseError as exc:  # the override is checked with the rest of the case (range, braking)
        raise InputError([(e["path"], f"{e['msg']} (from --speeds {speeds})") for e in exc.errors]) from None


def parse_speeds(text: str) -> tuple[float, float, float]:
    """``"START:STOP:STEP"`` (m/s, STOP inclusive) as three finite floats."""
    parts = text.split(":")
    bad = InputError([("--speeds", f"expected START:STOP:STEP in m/s (e.g. 90:100:5), got {text!r}")])
    if len(parts) != 3:
        raise bad
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise bad from None
    if not all(math.isfinite(v) for v in values):
        raise bad
    return values  # type: ignore[return-value]


def case_line(case) -> str:
    """One line describing a valid case."""
    from solver.case.describe import describe_trains

    s = case.analysis.speeds
    spans = " + ".join("/".join(f"{x:g}" for x in b.spans) for b in case.bridges)
    track = (f"track {case.track.left_approach:g} + {case.bridges_length:g} + {case.track.right_approach:g} m"
             if case.track else "no track")
    trains = describe_trains(case)
    return (f"{case.name!r}: {trains}, bridges {spans} m, {track}, "
            f"l = {case.mesh.element_length:g} m, {s.count} speeds {s.start:g}–{s.stop:g} m/s")


# --- validate ----------------------------------------------------------------

def configure_validate(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE.json", help="case document (docs/case-reference.md)")


def run_validate(args: argparse.Namespace) -> int:
    try:
        case = read_case(args.case)
    except InputError as exc:
        return _report(exc, f"{args.case} is not a valid case")
    print(f"valid: {case_line(case)}")
    return EXIT_OK


# --- sweep -------------------------------------------------------------------

def configure_sweep(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE.json", help="case document (docs/case-reference.md)")
    parser.add_argument("--out", required=True, metavar="DIR", help="directory for results.json and results.csv")
    parser.add_argument("--speeds", metavar="START:STOP:STEP",
                        help="speed range in m/s, STOP inclusive (default: the case's analysis.speeds)")
    parser.add_argument("--workers", type=_positive_int, default=1, metavar="N",
                        help="threads over the speeds (default 1)")
    parser.add_argument("--plot", action="store_true", help="also write DMF and peak figures (PNG, SVG) to DIR")
    parser.add_argument("--xlsx", action="store_true", help="also write results.xlsx (a sheet per train, units in "
                        "the headers)")
    parser.add_argument("--check-convergence", action="store_true", help="also solve the governing speeds with Δt/2 "
                        "and with the elements halved and report the change of each peak (as the case field "
                        "analysis.convergence_check)")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def run_sweep(args: argparse.Namespace) -> int:
    import solver

    try:
        case = read_case(args.case, args.speeds)
        _check_memory(case)
    except InputError as exc:
        return _report(exc, f"{args.case} cannot be run")
    out = _out_dir(args.out)
    if out is None:
        return EXIT_FAILED
    if args.check_convergence:
        case = case.model_copy(update={"analysis": case.analysis.model_copy(update={"convergence_check": True})})
    print(f"sweep: {case_line(case)}", file=sys.stderr)
    with ProgressBar("speeds", case.analysis.speeds.count) as bar:
        document = solver.run_sweep(case, workers=args.workers, on_progress=bar.update)
    written = _write(out / "results.json", json.dumps(document, allow_nan=False, indent=1) + "\n")
    written = written and _write(out / "results.csv", solver.results_csv(document))
    if args.xlsx:
        from solver.post.workbook import results_xlsx
        written = written and _write_bytes(out / "results.xlsx", results_xlsx(document))
    if not written:
        return EXIT_FAILED
    figures = _figures(document, out) if args.plot else []
    if figures is None:
        return EXIT_FAILED
    for warning in document["warnings"]:
        print(f"warning: {warning}", file=sys.stderr)
    print(f"wrote {out / 'results.json'}, {out / 'results.csv'}" + (f", {out / 'results.xlsx'}" if args.xlsx else "")
          + (f" and {len(figures)} figures" if figures else "") + f" ({len(document['speeds'])} speeds)")
    for line in summary_lines(document):
        print(line)
    return EXIT_OK


def _check_memory(case) -> None:
    """An InputError naming the field to change where a step of the sweep would need more memory than this machine
    has (:func:`solver.case.size.memory_problem`; nothing is built)."""
    from solver.case import json_path, train_cases
    from solver.case.size import memory_problem, size_of_case

    try:
        limit = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):  # not a POSIX system that tells
        return
    speeds = case.analysis.speeds.values()
    for _, sub in train_cases(case):
        if problem := memory_problem(sub, size_of_case(sub, speeds), limit, "this machine's memory"):
            raise InputError([(json_path(problem[0]), problem[1])])


def summary_lines(document: dict) -> list[str]:
    """One line per code check (``check <id>: ...``) and, for several trains, per bridge monitor the envelope's
    peak deflection and the train that governs it."""
    from solver.post.checks import summary_lines as check_lines

    lines = []
    if "envelope" in document:
        for name, entry in document["monitors"].items():
            block = entry.get("displacement")
            if entry.get("on") != "bridge" or not block or not document["speeds"]:
                continue
            i = max(range(len(block["max"])), key=lambda k: block["max"][k])
            lines.append(f"envelope of {len(document['envelope']['trains'])} trains, {name}: peak deflection "
                         f"{block['max'][i]:.4g} m at {document['speeds'][i]:g} m/s "
                         f"({block['governing_train']['max'][i]})")
    if "checks" in document:
        lines += [f"check {line}" for line in check_lines(document["checks"])]
    if safety := document.get("running_safety"):
        ratios = safety["unloading_ratio"]
        if any(r is not None for r in ratios):
            i = max((k for k, r in enumerate(ratios) if r is not None), key=lambda k: ratios[k])
            lost = max((t for t in safety["contact_loss_time"] if t is not None), default=0.0)
            raw = max(r for r in safety["unloading_ratio_raw"] if r is not None)
            lines.append(f"running safety: largest wheel unloading ΔP/P = {ratios[i]:.3g} at "
                         f"{document['speeds'][i]:g} m/s (raw {raw:.3g}); "
                         f"{safety['contact_loss_count']} contact losses over the bridges"
                         + (f", at most {lost:.3g} s at a speed" if lost else ""))
    if "convergence" in document:
        block = document["convergence"]
        exceeded = sum(it["exceeded"] for it in block["items"])
        lines.append(f"convergence: {len(block['items'])} peaks at {len(block['runs'])} governing speeds solved again "
                     f"with Δt/2 and with the elements halved: " + ("all within their tolerances" if not exceeded
                                                                     else f"{exceeded} beyond their tolerance"))
    return lines


def _out_dir(path: str) -> Path | None:
    """The output directory, created if needed; None (after a message) if it cannot be."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"ttbi: cannot create {out}: {exc.strerror or exc}", file=sys.stderr)
        return None
    return out


def _write(path: Path, text: str) -> bool:
    return _write_bytes(path, text.encode("utf-8"))


def _write_bytes(path: Path, data: bytes) -> bool:
    try:
        path.write_bytes(data)
    except OSError as exc:
        print(f"ttbi: cannot write {path}: {exc.strerror or exc}", file=sys.stderr)
        return False
    return True


def _figures(document: dict, out: Path) -> list[Path] | None:
    from solver.post.plots import write_figures

    try:
        return write_figures(document, out)
    except OSError as exc:
        print(f"ttbi: cannot write the figures to {out}: {exc.strerror or exc}", file=sys.stderr)
        return None


# --- plot --------------------------------------------------------------------

def configure_plot(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("results", metavar="RESULTS.json", help="results document written by `ttbi sweep`")
    parser.add_argument("--out", required=True, metavar="DIR", help="directory for the PNG and SVG figures")


def read_results(path: str) -> dict:
    """A results document (``ttbi schema results``) from ``path``.

    Raises
    ------
    InputError
        If the file cannot be read, is not JSON or is not a results document.
    """
    from solver.post.results import SCHEMA

    data = _read_bytes(path)
    try:
        document = json.loads(data)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        where = f" at line {exc.lineno} column {exc.colno}" if isinstance(exc, json.JSONDecodeError) else ""
        raise InputError([("$", f"malformed JSON: {getattr(exc, 'msg', exc)}{where}")]) from None
    if not isinstance(document, dict) or document.get("schema") != SCHEMA:
        raise InputError([("$.schema", f"not a results document (expected \"schema\": \"{SCHEMA}\")")])
    for key in ("speeds", "monitors"):
        if key not in document:
            raise InputError([(f"$.{key}", "this field is required")])
    return document


def run_plot(args: argparse.Namespace) -> int:
    try:
        document = read_results(args.results)
    except InputError as exc:
        return _report(exc, f"{args.results} cannot be plotted")
    out = _out_dir(args.out)
    if out is None:
        return EXIT_FAILED
    figures = _figures(document, out)
    if figures is None:
        return EXIT_FAILED
    print(f"wrote {len(figures)} figures to {out}")
    return EXIT_OK


# --- report ------------------------------------------------------------------

def configure_report(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("results", metavar="RESULTS.json", help="results document written by `ttbi sweep` (it "
                        "carries its case)")
    parser.add_argument("--out", required=True, metavar="REPORT.pdf", help="the PDF to write")
    parser.add_argument("--case", metavar="CASE.json", help="the case, for results that do not carry it")


def run_report(args: argparse.Namespace) -> int:
    """The calculation report (solver.post.report) of a results document."""
    from solver.post.report import ReportError, report_pdf

    try:
        document = read_results(args.results)
        case = json.loads(_read_bytes(args.case)) if args.case else None
        pdf = report_pdf(document, case)
    except InputError as exc:
        return _report(exc, f"{args.results} cannot be reported")
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        return _report(InputError([("$", f"malformed JSON: {exc}")]), f"{args.case} is not a case")
    except ReportError as exc:
        return _report(InputError([("$.case", str(exc))]), f"{args.results} cannot be reported")
    out = Path(args.out)
    if out.parent != Path() and _out_dir(str(out.parent)) is None:
        return EXIT_FAILED
    if not _write_bytes(out, pdf):
        return EXIT_FAILED
    print(f"wrote {out} ({len(pdf) / 1e3:.0f} kB, {len(document['speeds'])} speeds)")
    return EXIT_OK


# --- schema ------------------------------------------------------------------

def configure_schema(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("document", choices=("case", "results"), help="which document's JSON Schema to print")


def run_schema(args: argparse.Namespace) -> int:
    from solver.case.schema import case_json_schema
    from solver.post.results import results_schema

    schema = case_json_schema() if args.document == "case" else results_schema()
    print(json.dumps(schema, indent=1, ensure_ascii=False))
    return EXIT_OK


# --- study -------------------------------------------------------------------

def configure_study(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("study", metavar="STUDY.json", help="study document (docs/service.md, Studies)")
    parser.add_argument("--out", required=True, metavar="DIR", help="directory for each variant's results, "
                        "comparison.json and the overlay figures")
    parser.add_argument("--workers", type=_positive_int, default=1, metavar="N",
                        help="threads over the speeds of each variant (default 1)")


def run_study(args: argparse.Namespace) -> int:
    """One ``run_sweep`` per variant, then the overlays (:mod:`solver.study`)."""
    import solver
    from solver import study as studies

    try:
        study, variants = studies.expand(json.loads(_read_bytes(args.study)))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        return _report(InputError([("$", f"malformed JSON: {exc}")]), f"{args.study} is not a study")
    except solver.CaseError as exc:
        return _report(InputError([(e["path"], e["msg"]) for e in exc.errors]), f"{args.study} cannot be run")
    except InputError as exc:
        return _report(exc, f"{args.study} cannot be run")
    out = _out_dir(args.out)
    if out is None:
        return EXIT_FAILED
    documents = []
    for v in variants:
        print(f"study variant {v['index']} ({v['label']}): {case_line(v['case'])}", file=sys.stderr)
        documents.append(solver.run_sweep(v["case"], workers=args.workers))
        folder = _out_dir(str(out / studies.variant_folder(v["index"], v["label"])))
        if folder is None or not (_write(folder / "results.json", json.dumps(documents[-1], allow_nan=False,
                                                                              indent=1) + "\n")
                                  and _write(folder / "results.csv", solver.results_csv(documents[-1]))):
            return EXIT_FAILED
    try:
        figures = studies.write_comparison(study, variants, documents, out)
    except OSError as exc:
        print(f"ttbi: cannot write the comparison to {out}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_FAILED
    print(f"wrote {len(variants)} variants, {out / 'comparison.json'} and {len(figures)} figures to {out}")
    return EXIT_OK


# --- the parser --------------------------------------------------------------

def configure_api(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--host", help="address to bind (default TTBI_API_HOST, 127.0.0.1)")
    parser.add_argument("--port", type=_positive_int, help="port (default TTBI_API_PORT, 8000)")


def _without_service_extras(command: str) -> bool:
    """True (after one line saying what to install) when a module of the service extra is missing."""
    missing = [name for name in SERVICE_MODULES if importlib.util.find_spec(name) is None]
    if missing:
        print(f"ttbi {command} needs the service extras ({', '.join(missing)} not installed): "
              f"pip install 'ttbi[service]'", file=sys.stderr)
    return bool(missing)


def run_api(args: argparse.Namespace) -> int:
    if _without_service_extras("api"):
        return EXIT_BAD_INPUT
    from app.cli import run_api as serve  # the service extras, imported only for this command
    serve(args.host, args.port)
    return EXIT_OK


def configure_worker(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--concurrency", type=_positive_int,
                        help="pool processes (default TTBI_WORKER_CONCURRENCY, the CPU count)")


def run_worker(args: argparse.Namespace) -> int:
    if _without_service_extras("worker"):
        return EXIT_BAD_INPUT
    from worker.cli import run_worker as work  # the service extras, imported only for this command
    work(args.concurrency)
    return EXIT_OK


class Subcommand(NamedTuple):
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


#: Sub-command name → (one-line help, argument set-up, body).  Add more here (``api``, ``worker``).
SUBCOMMANDS: dict[str, Subcommand] = {
    "validate": Subcommand("check a case document; exit 2 with its errors", configure_validate, run_validate),
    "sweep": Subcommand("run a speed sweep and write results.json and results.csv", configure_sweep, run_sweep),
    "plot": Subcommand("write DMF and peak-versus-speed figures from results.json", configure_plot, run_plot),
    "report": Subcommand("write the calculation report (PDF) of results.json", configure_report, run_report),
    "schema": Subcommand("print the JSON Schema of the case or the results document", configure_schema, run_schema),
    "study": Subcommand("run a parametric study locally: each variant's results and overlay figures",
                        configure_study, run_study),
    "api": Subcommand("run the REST API (configured by TTBI_* variables)", configure_api, run_api),
    "worker": Subcommand("run a Celery worker for the API's jobs (TTBI_* variables)", configure_worker, run_worker),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ttbi", description="Train–track–bridge dynamic interaction "
                                     "(Lou, Yu & Zeng 2007): validate cases, run speed sweeps, plot results.")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, command in SUBCOMMANDS.items():
        sub = commands.add_parser(name, help=command.help, description=command.help)
        command.configure(sub)
        sub.set_defaults(run=command.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ttbi`` command line with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2): argparse has printed it
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    # before numpy loads its BLAS: the speeds run on our threads, and BLAS's own threads would only spin
    # against them (Example 1's default-model sweep with --workers 2: 11–15 % of its wall time)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
