"""The ``ttbi`` command line, run as a real subprocess: validate, sweep (with plots and xlsx), plot, report,
schema."""

import csv
import io
import json
import math
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from conftest import CASES, ROOT, case_dict

from solver.post.results import results_schema

VERIFICATION = CASES / "lou2007-verification.json"


def ttbi(*args, cwd=None) -> subprocess.CompletedProcess:
    script = Path(sys.executable).with_name("ttbi")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "ttbi.cli"]
    return subprocess.run(command + [str(a) for a in args], capture_output=True, text=True, timeout=300,
                          cwd=cwd or ROOT)


def write_case(tmp_path: Path, change, name="case.json") -> Path:
    data = case_dict("lou2007-verification")
    change(data)
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def test_validate_a_good_case():
    run = ttbi("validate", VERIFICATION)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("valid: 'Lou 2007 Sect. 4 verification")
    assert "5 × full vehicle" in lines[0] and "101 speeds 10–110 m/s" in lines[0]


def _set(*keys_value):
    *keys, value = keys_value

    def change(data):
        target = data
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value
    return change


BAD_CASES = {
    "negative mass": (_set("vehicle", "car_body", "mass", -41750.0), "$.vehicle.car_body.mass"),
    "zero span": (_set("bridges", 0, "spans", [0.0]), "$.bridges[0].spans[0]"),
    "element length divides nothing": (_set("bridges", 0, "spans", [31.0]), "$.bridges[0].spans[0]"),
    "unknown field": (_set("bridges", 0, "colour", "red"), "$.bridges[0].colour"),
    "monitor off the bridge": (_set("monitors", 0, "x", 48.0), "$.monitors[0].x"),
    "empty train": (_set("train", "n_vehicles", 0), "$.train.n_vehicles"),
}


@pytest.mark.parametrize("problem", BAD_CASES)
def test_validate_a_bad_case_names_the_field(tmp_path, problem):
    change, path = BAD_CASES[problem]
    run = ttbi("validate", write_case(tmp_path, change))
    assert run.returncode == 2
    assert "Traceback" not in run.stderr + run.stdout
    assert any(line.startswith(f"{path}: ") for line in run.stderr.splitlines()), run.stderr


def test_validate_nan_and_infinity(tmp_path):
    text = VERIFICATION.read_text().replace('"E": 29430000000.0', '"E": NaN').replace('"I": 2.88', '"I": Infinity')
    (tmp_path / "nan.json").write_text(text)
    run = ttbi("validate", tmp_path / "nan.json")
    assert run.returncode == 2 and "Traceback" not in run.stderr
    lines = run.stderr.splitlines()
    assert any(line.startswith("$.bridges[0].E: ") for line in lines), run.stderr
    assert any(line.startswith("$.bridges[0].I: ") for line in lines), run.stderr


def test_validate_malformed_json_and_missing_file(tmp_path):
    (tmp_path / "broken.json").write_text('{"name": "x", "vehicle": ')
    run = ttbi("validate", tmp_path / "broken.json")
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert "$: malformed JSON" in run.stderr and "line 1" in run.stderr
    run = ttbi("validate", tmp_path / "nowhere.json")
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert "$: cannot read" in run.stderr and "nowhere.json" in run.stderr


@pytest.mark.parametrize("speeds, message", [("90:100", "--speeds: expected START:STOP:STEP"),
                                             ("100:90:5", "$.analysis.speeds.stop: stop must not be below start"),
                                             ("90:100:-5", "$.analysis.speeds.step: ")])
def test_sweep_refuses_bad_speeds(tmp_path, speeds, message):
    run = ttbi("sweep", VERIFICATION, "--out", tmp_path / "out", "--speeds", speeds)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert message in run.stderr, run.stderr
    assert not (tmp_path / "out" / "results.json").exists()


def test_sweep_refuses_a_bad_case(tmp_path):
    run = ttbi("sweep", write_case(tmp_path, BAD_CASES["negative mass"][0]), "--out", tmp_path / "out")
    assert run.returncode == 2 and "$.vehicle.car_body.mass: " in run.stderr and "Traceback" not in run.stderr


def test_sweep_refuses_a_case_larger_than_the_machine(tmp_path):
    """Δt_max = 1 ns: 10⁹ steps a speed, terabytes of state history; refused at its field before anything is built
    (it was a numpy allocation error and a traceback)."""
    case = write_case(tmp_path, lambda d: d["analysis"].update(dt_max=1e-9))
    run = ttbi("sweep", case, "--out", tmp_path / "out", "--speeds", "90:90:1")
    assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr
    assert "$.analysis.dt_max: the job needs too much memory" in run.stderr and "this machine's memory" in run.stderr


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    run = ttbi("sweep", VERIFICATION, "--out", out, "--speeds", "90:100:5", "--workers", "2", "--plot", "--xlsx")
    return run, out


FIGURES = ["bridge_mid-displacement-dmf", "bridge_mid-displacement-peak", "bridge_mid-acceleration-peak",
           "bridge_mid-moment-dmf", "bridge_mid-moment-peak", "contact-force-peak", "running-safety-peak"]


def test_sweep_writes_results_json(sweep):
    run, out = sweep
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr
    assert "3/3" in run.stderr  # the progress bar reached the end
    document = json.loads((out / "results.json").read_text())
    assert document["schema"] == "ttbi.results/1"
    assert document["speeds"] == [90.0, 95.0, 100.0]
    disp = document["monitors"]["bridge_mid"]["displacement"]
    assert len(disp["max"]) == len(disp["dmf"]) == 3
    for m, d in zip(disp["max"], disp["dmf"]):
        assert math.isclose(d, m / disp["static_max"], rel_tol=1e-12)
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(document, results_schema())


def test_sweep_writes_results_csv(sweep):
    _, out = sweep
    document = json.loads((out / "results.json").read_text())
    rows = list(csv.reader(io.StringIO((out / "results.csv").read_text())))
    header, data = rows[0], rows[1:]
    assert len(data) == 3
    assert header[0] == "speed [m/s]" and [float(r[0]) for r in data] == [90.0, 95.0, 100.0]
    column = header.index("bridge_mid.displacement.dmf [-]")
    dmf = document["monitors"]["bridge_mid"]["displacement"]["dmf"]
    assert [float(r[column]) for r in data] == pytest.approx(dmf, rel=1e-12)


def test_sweep_plots_png_and_svg(sweep):
    _, out = sweep
    for name in FIGURES:
        assert (out / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert ET.parse(out / f"{name}.svg").getroot().tag.endswith("svg")


def test_plot_from_results_json(sweep, tmp_path):
    _, out = sweep
    results = tmp_path / "results.json"
    shutil.copy(out / "results.json", results)
    run = ttbi("plot", results, "--out", tmp_path / "figures")
    assert run.returncode == 0, run.stderr
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(
        f"{n}.{f}" for n in FIGURES for f in ("png", "svg"))
    run = ttbi("plot", VERIFICATION, "--out", tmp_path / "nothing")
    assert run.returncode == 2 and "$.schema: not a results document" in run.stderr


def test_sweep_writes_results_xlsx(sweep):
    from openpyxl import load_workbook

    _, out = sweep
    document = json.loads((out / "results.json").read_text())
    book = load_workbook(out / "results.xlsx", read_only=True)
    assert book.sheetnames == ["summary", "results"]
    rows = list(book["results"].iter_rows(values_only=True))
    header, data = rows[0], rows[1:]
    assert header[:2] == ("speed [m/s]", "speed [km/h]") and [r[1] for r in data] == pytest.approx([324, 342, 360])
    dmf = data and [r[header.index("bridge_mid.displacement.dmf [-]")] for r in data]
    assert dmf == pytest.approx(document["monitors"]["bridge_mid"]["displacement"]["dmf"], rel=1e-14)
    summary = {r[0]: r[1] for r in book["summary"].iter_rows(values_only=True) if r and r[0]}
    assert summary["case SHA-256"] == document["case_sha256"]


def test_report_from_the_sweeps_results(sweep, tmp_path):
    _, out = sweep
    document = json.loads((out / "results.json").read_text())
    run = ttbi("report", out / "results.json", "--out", tmp_path / "filed" / "report.pdf")
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith(f"wrote {tmp_path / 'filed' / 'report.pdf'}")
    pdf = (tmp_path / "filed" / "report.pdf").read_bytes()
    assert pdf.startswith(b"%PDF-")
    if shutil.which("pdftotext"):
        text = subprocess.run(["pdftotext", str(tmp_path / "filed" / "report.pdf"), "-"], capture_output=True,
                              text=True, check=True).stdout
        assert document["case_sha256"] in "".join(text.split()) and "Calculation report" in text
    run = ttbi("report", out / "results.csv", "--out", tmp_path / "no.pdf")
    assert run.returncode == 2 and "malformed JSON" in run.stderr and not (tmp_path / "no.pdf").exists()


@pytest.mark.parametrize("which", ["case", "results"])
def test_schema_prints_the_json_schema(which):
    from solver.case.schema import case_json_schema

    run = ttbi("schema", which)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout) == (case_json_schema() if which == "case" else results_schema())
    assert ttbi("schema", "study").returncode == 2


@pytest.mark.parametrize("command, absent", [
    (["validate", ROOT / "examples" / "cases" / "lou2007-ex1-full.json"], ("numpy", "numba", "scipy")),
    (["sweep", ROOT / "bench" / "cases" / "hslm-a-20m-envelope.json", "--speeds", "100:102:2"],
     ("scipy.sparse", "scipy.signal", "tqdm", "matplotlib")),
])
def test_a_command_imports_only_what_it_needs(tmp_path, command, absent):
    """What a process start costs: ``validate`` needs the case models alone; the modal path (an HSLM envelope)
    needs no sparse matrices, no scipy.signal and no plotting (numba's first call imports scipy.linalg)."""
    probe = tmp_path / "probe.py"
    probe.write_text("import runpy, sys\nsys.argv = ['ttbi'] + sys.argv[1:]\n"
                     "try:\n    runpy.run_module('ttbi.cli', run_name='__main__')\nexcept SystemExit as exc:\n"
                     "    assert not exc.code, exc.code\nprint(' '.join(sorted(sys.modules)))\n")
    if command[0] == "sweep":
        command = command + ["--out", tmp_path / "out"]
    run = subprocess.run([sys.executable, str(probe)] + [str(c) for c in command], capture_output=True, text=True,
                         timeout=300, cwd=ROOT)
    assert run.returncode == 0, run.stderr[-2000:]
    loaded = set(run.stdout.strip().splitlines()[-1].split())
    assert not [m for m in absent if m in loaded], sorted(m for m in loaded if m.split(".")[0] in
                                                          {a.split(".")[0] for a in absent})
