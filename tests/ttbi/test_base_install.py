"""The base install (``pip install ttbi``, no extras) runs the command line: in a fresh virtual environment
of its own (no system site-packages, so none of the service extras), ``ttbi validate`` and ``ttbi study`` on a
shipped example study work, and ``ttbi api`` and ``ttbi worker`` say in one line what to install and exit 2.

It installs the project's dependencies into that environment (from pip's cache or the configured index) and
runs a study of 2 × 96 speeds: minutes, hence the ``install`` marker.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import venv

import pytest
from conftest import ROOT, case_dict

import solver
from solver import study

pytestmark = pytest.mark.install

STUDY = ROOT / "examples" / "studies" / "lou2007-ex1-vehicle-models.json"
CHECKED_SPEEDS = {"start": 60.0, "stop": 120.0, "step": 60.0}  # m/s: two of the study's speeds
SERVICE = ("fastapi", "uvicorn", "pydantic_settings", "sqlalchemy", "celery", "redis", "plotly")


def run(*command, cwd=ROOT, timeout=1800) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in command], capture_output=True, text=True, cwd=cwd, timeout=timeout)


@pytest.fixture(scope="module")
def base_env(tmp_path_factory):
    """A virtual environment with ``pip install <a copy of the repository>``; the copy keeps the build
    files (``build/``, ``*.egg-info``) out of the working tree."""
    tmp = tmp_path_factory.mktemp("base-install")
    source = tmp / "ttbi"
    files = run("git", "ls-files", "-z").stdout.split("\0")
    for name in filter(None, files):
        if (ROOT / name).is_file():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, source / name)
    venv.create(tmp / "venv", with_pip=True)
    python = tmp / "venv" / "bin" / "python"
    installed = run(python, "-m", "pip", "install", "-q", "--no-compile", "--disable-pip-version-check", source)
    assert installed.returncode == 0, installed.stderr[-3000:]
    return tmp / "venv" / "bin"


def test_the_base_install_has_no_service_extras(base_env):
    probe = run(base_env / "python", "-c", f"import importlib.util as u; print([m for m in {SERVICE!r} "
                                            f"if u.find_spec(m)])", cwd=base_env)
    assert probe.returncode == 0 and probe.stdout.strip() == "[]", probe.stdout + probe.stderr


def test_validate_and_study_run_on_the_base_install(base_env, tmp_path):
    valid = run(base_env / "ttbi", "validate", ROOT / "examples" / "cases" / "lou2007-verification.json")
    assert valid.returncode == 0, valid.stderr
    assert valid.stdout.startswith("valid: 'Lou 2007 Sect. 4 verification")

    # the shipped study at two of its speeds (the base install is what is tested, not the sweep's length)
    document = json.loads(STUDY.read_text(encoding="utf-8"))
    for variation in document["variations"]:
        variation["set"] = {**variation["set"], "analysis.speeds": CHECKED_SPEEDS}
    short_study = tmp_path / "study.json"
    short_study.write_text(json.dumps(document), encoding="utf-8")
    out = tmp_path / "study"
    ran = run(base_env / "ttbi", "study", short_study, "--out", out, "--workers", "2")
    assert ran.returncode == 0, ran.stderr[-3000:]
    _, variants = study.expand(document)
    comparison = json.loads((out / "comparison.json").read_text(encoding="utf-8"))
    assert comparison["labels"] == [v["label"] for v in variants] == ["whole vehicle (full)", "half vehicle"]
    assert comparison["figures"] and all((out / "figures" / f"{name}.svg").is_file()
                                         for name in comparison["figures"])
    for entry, variant in zip(comparison["variants"], variants):
        results = json.loads((out / entry["folder"] / "results.json").read_text(encoding="utf-8"))
        expected = solver.run_sweep(variant["case"])
        assert results["speeds"] == expected["speeds"] == [60.0, 120.0]
        for quantity in ("displacement", "moment"):
            got = results["monitors"]["bridge_mid"][quantity]["max"]
            assert got == pytest.approx(expected["monitors"]["bridge_mid"][quantity]["max"], rel=1e-9)
    assert variants[0]["case"].vehicle == solver.parse_case(case_dict("lou2007-ex1-full")).vehicle


@pytest.mark.parametrize("command", ["api", "worker"])
def test_the_service_commands_name_the_extras_in_one_line(base_env, command):
    refused = run(base_env / "ttbi", command)
    assert refused.returncode == 2
    assert refused.stdout == ""
    lines = refused.stderr.splitlines()
    assert len(lines) == 1 and "pip install 'ttbi[service]'" in lines[0] and "Traceback" not in refused.stderr


def test_sweep_plot_report_and_schema_run_on_the_base_install(base_env, tmp_path):
    """What an engineer files comes from the base install too: results.xlsx, figures, the PDF report (fpdf2 and
    openpyxl are base dependencies) and the JSON Schemas."""
    case = ROOT / "examples" / "cases" / "ave-20m-simple-span.json"
    out = tmp_path / "ave"
    swept = run(base_env / "ttbi", "sweep", case, "--out", out, "--speeds", "90:96:3", "--xlsx", "--plot")
    assert swept.returncode == 0, swept.stderr[-3000:]
    document = json.loads((out / "results.json").read_text(encoding="utf-8"))
    expected = solver.run_sweep(solver.parse_case(case.read_text(encoding="utf-8")), speeds=[90.0, 93.0, 96.0])
    assert document["monitors"]["midspan"]["displacement"]["max"] == pytest.approx(
        expected["monitors"]["midspan"]["displacement"]["max"], rel=1e-9)
    assert (out / "results.xlsx").read_bytes().startswith(b"PK") and (out / "midspan-displacement-dmf.svg").is_file()
    plotted = run(base_env / "ttbi", "plot", out / "results.json", "--out", tmp_path / "figures")
    assert plotted.returncode == 0, plotted.stderr[-3000:]
    reported = run(base_env / "ttbi", "report", out / "results.json", "--out", tmp_path / "report.pdf")
    assert reported.returncode == 0, reported.stderr[-3000:]
    assert (tmp_path / "report.pdf").read_bytes().startswith(b"%PDF-")
    for which in ("case", "results"):
        schema = run(base_env / "ttbi", "schema", which)
        assert schema.returncode == 0 and json.loads(schema.stdout)["$schema"].startswith("https://json-schema.org/")
