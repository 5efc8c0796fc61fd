"""The calculation report (solver.post.report), rendered and read back with poppler (pdftotext, pdfimages,
pdftoppm): what it says must be what the results say — inputs, model, resonance speeds, code checks with
km/h, per-monitor peaks and figures, convergence, warnings, version and case hash."""

import copy
import hashlib
import json
import shutil
import subprocess

import pytest
from conftest import case_dict

from solver import parse_case, run_sweep
from solver.case.base import KMH_PER_MS as KMH
from solver.post.plots import figure_names
from solver.post.report import ReportError, number, report_pdf

pytestmark = pytest.mark.skipif(shutil.which("pdftotext") is None, reason="poppler-utils (pdftotext) not installed")


def pdf_text(pdf: bytes, tmp_path, layout: bool = False) -> str:
    path = tmp_path / "report.pdf"
    path.write_bytes(pdf)
    args = ["pdftotext", *(["-layout"] if layout else []), str(path), "-"]
    return subprocess.run(args, check=True, capture_output=True, text=True).stdout


def one_line(text: str) -> str:
    return " ".join(text.split())


@pytest.fixture(scope="module")
def ex1():
    """Example 1 (track, three spans, five full vehicles) at three speeds, with checks at v_d = 80 m/s."""
    d = case_dict("lou2007-ex1-full")
    d["checks"] = {"design_speed": 80.0}
    return run_sweep(parse_case(d), speeds=[60.0, 96.0, 104.0])


@pytest.fixture(scope="module")
def ex1_pdf(ex1) -> bytes:
    return report_pdf(ex1)


@pytest.fixture(scope="module")
def envelope():
    """HSLM-A1 and the AVE on the shipped 20 m span, checked at 300 km/h."""
    d = case_dict("ave-20m-simple-span")
    d["trains"] = [{"library": "HSLM-A1"}, d.pop("train")]
    return run_sweep(parse_case(d), speeds=[80.0, 90.0, 93.0, 99.0])


def test_the_report_says_what_the_results_say(ex1, ex1_pdf, tmp_path):
    pdf = ex1_pdf
    assert pdf.startswith(b"%PDF-")
    text = one_line(pdf_text(pdf, tmp_path))
    case = ex1["case"]
    # who computed what
    sha = hashlib.sha256(json.dumps(case, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
    assert ex1["case_sha256"] == sha and sha in text.replace(" ", "")
    assert f"ttbi {ex1['solver']['version']}" in text and ex1["case_name"] in text
    # inputs
    assert "5 vehicles, Ld = 6 m" in text
    assert "24 m, 24 m" in text and "30 + 30 + 30" in text  # approaches, spans
    assert "3 speeds from 60 m/s (216 km/h) to 104 m/s (374.4 km/h)" in text
    assert "method = wilson_theta, theta = 1.4" in text
    # model: DOF, frequencies, resonance speeds v = d f1 / n with d = 8.75 + 8.75 + 6 = 23.5 m
    assert f"{ex1['solver']['n_dof']} degrees of freedom" in text
    f1 = ex1["bridge_modes"][0]["frequency_hz"][0]
    assert number(f1) in text and "d = L1 + L2 + Ld = 8.75 + 8.75 + 6 m" in text
    for n in (1, 2, 3):  # (a table cell's two lines are read column by column)
        v = 23.5 * f1 / n
        assert f"{v:.4g} m/s" in text and f"{v * KMH:.4g} km/h" in text
    # running safety: the largest unloading ratio, filtered and raw, and the losses of contact
    safety = ex1["running_safety"]
    assert "Running safety: wheel unloading" in text and "contact losses over the bridges 0" in text
    assert f"unloading ratio ΔP/P, filtered {number(max(safety['unloading_ratio']))}" in text
    assert f"unloading ratio ΔP/P, raw {number(max(safety['unloading_ratio_raw']))}" in text
    # code checks: each with its verdict and its speed in m/s and km/h
    for item in ex1["checks"]["items"]:
        assert item["id"].replace("_", " ") in text
        if item["status"] in ("pass", "fail"):
            assert number(item["value"]) in text
            assert f"{item['speed']:.4g} m/s" in text and f"{item['speed'] * KMH:.4g} km/h" in text
    verdicts = text.count("PASS") + text.count("FAIL")
    assert verdicts >= sum(it["status"] in ("pass", "fail") for it in ex1["checks"]["items"])
    # every monitor, its largest peak and where
    disp = ex1["monitors"]["bridge_mid"]["displacement"]
    i = max(range(3), key=lambda k: disp["max"][k])
    assert "bridge_mid (bridge, x = 69 m)" in text
    assert f"{number(disp['max'][i])} m {ex1['speeds'][i]:.4g} m/s ({ex1['speeds'][i] * KMH:.4g} km/h)" in text
    for monitor in ex1["monitors"]:
        assert monitor in text
    # closing sections
    assert "No convergence check was run" in text
    for warning in ex1["warnings"]:
        assert one_line(warning)[:60] in text


def test_every_figure_is_in_the_report(ex1, ex1_pdf, tmp_path):
    path = tmp_path / "report.pdf"
    path.write_bytes(ex1_pdf)
    listing = subprocess.run(["pdfimages", "-list", str(path)], check=True, capture_output=True, text=True).stdout
    images = [line for line in listing.splitlines()[2:] if line.strip()]
    assert len(images) == len(figure_names(ex1))  # per monitor its DMF and peak figures, and the contact force
    subprocess.run(["pdftoppm", "-r", "30", "-png", str(path), str(tmp_path / "page")], check=True)
    pages = sorted(tmp_path.glob("page*.png"))
    info = subprocess.run(["pdfinfo", str(path)], check=True, capture_output=True, text=True).stdout
    assert len(pages) == int(info.split("Pages:")[1].split()[0]) >= 4


def test_an_envelope_report_names_the_governing_trains(envelope, tmp_path):
    text = one_line(pdf_text(report_pdf(envelope), tmp_path))
    assert "HSLM-A1" in text and "AVE" in text
    assert "d = 18 m, the most frequent distance" in text and "d = 18.7 m, the most frequent distance" in text
    acceleration = envelope["checks"]["items"][0]
    assert acceleration["id"] == "deck_acceleration" and acceleration["status"] == "fail"
    assert f"midspan, {acceleration['train']} FAIL" in text
    assert "52 axles, x [m] behind the first axle / load [kN]: 0/172.1, 3/172.1, 14/170.7" in text


def test_a_convergence_block_is_rendered(envelope, tmp_path):
    document = copy.deepcopy(envelope)
    document["convergence"] = {
        "tolerance": {"bridge": 0.005}, "refinements": {"dt_half": "Δt/2", "l_half": "elements halved"}, "runs": [],
        "passed": False, "items": [
            {"group": "bridge", "monitor": "midspan", "quantity": "displacement", "stat": "max", "speed": 96.0,
             "change_dt_half": 0.0012, "change_l_half": 0.0071, "tolerance": 0.005, "exceeded": True},
            {"group": "contact", "monitor": None, "quantity": "contact_force", "stat": "min", "speed": 90.0,
             "change_dt_half": 0.01, "change_l_half": None, "tolerance": 0.03, "exceeded": False}]}
    text = one_line(pdf_text(report_pdf(document), tmp_path))
    assert "solved again with Δt/2 and with elements halved" in text
    assert "midspan displacement max 96 m/s" in text and "0.12 % 0.71 % 0.5 % EXCEEDED" in text
    assert "contact contact_force min 90 m/s" in text and "1% – 3 % of P within" in text


def test_results_without_a_case_need_one(envelope, tmp_path):
    document = {k: v for k, v in envelope.items() if k not in ("case", "case_sha256")}
    with pytest.raises(ReportError, match="carries no case"):
        report_pdf(document)
    text = one_line(pdf_text(report_pdf(document, envelope["case"]), tmp_path))
    assert envelope["case_sha256"] in text.replace(" ", "")
