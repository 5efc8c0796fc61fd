"""What engineers file, over real HTTP with real workers (the service of test_e2e, SQLite and PostgreSQL):
the calculation report (``report.pdf``, read back with pdftotext), the spreadsheet (``results.xlsx``, read
back with openpyxl), the JSON Schemas, the AVE example — a train given by its axles — in an envelope with
HSLM-A1, and a study whose variants are such envelopes."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys

import jsonschema
import pytest
from conftest import case_dict
from openpyxl import load_workbook

from solver.case.schema import case_json_schema
from solver.post.results import results_schema

from .support import ROOT, assert_same_results, reference, wait_for
from .test_e2e import service  # noqa: F401  (the API and two workers, once per database)

AVE = case_dict("ave-20m-simple-span")
SPEEDS = {"start": 90.0, "stop": 96.0, "step": 3.0}  # 3 speeds around the AVE's first resonance (93.5 m/s)
ENVELOPE = {**{k: v for k, v in AVE.items() if k != "train"}, "name": "HSLM-A1 and the AVE on a 20 m span",
            "trains": [{"library": "HSLM-A1"}, AVE["train"]]}


def test_the_schemas_are_served(service):  # noqa: F811
    for name, expected in (("case", case_json_schema()), ("results", results_schema())):
        r = service.client.get(f"/v1/schemas/{name}.json")
        assert r.status_code == 200 and r.headers["content-type"] == "application/schema+json"
        assert r.json() == expected
        jsonschema.Draft202012Validator.check_schema(r.json())
    jsonschema.validate(AVE, service.client.get("/v1/schemas/case.json").json())


def test_the_ave_example_is_offered_and_runs(service):  # noqa: F811
    examples = {e["id"]: e for e in service.client.get("/v1/examples").json()["data"]}
    ave = examples["ave-20m-simple-span"]
    assert ave["case"] == AVE and len(ave["case"]["train"]["axles"]) == 52
    job = service.post_job({"case": ave["case"], "speeds": SPEEDS})
    done = service.wait_job(job["id"], timeout=120)
    assert done["status"] == "succeeded", done
    results = service.results(job["id"])
    assert_same_results(results, reference(AVE, SPEEDS))
    assert results["train"]["kind"] == "axles" and results["train"]["n_axles"] == 52


@pytest.fixture(scope="module")
def envelope_job(service):  # noqa: F811
    job = service.post_job({"case": ENVELOPE, "speeds": SPEEDS})
    done = service.wait_job(job["id"], timeout=120)
    assert done["status"] == "succeeded", done
    assert done["links"]["report"] == f"/v1/jobs/{job['id']}/report.pdf"
    return job["id"], service.results(job["id"])


def test_the_report_of_a_job(service, envelope_job, tmp_path):  # noqa: F811
    job_id, results = envelope_job
    assert_same_results(results, reference(ENVELOPE, SPEEDS))
    jsonschema.validate(results, results_schema())
    r = service.client.get(f"/v1/jobs/{job_id}/report.pdf")
    assert r.status_code == 200 and r.headers["content-type"] == "application/pdf", r.text
    assert r.content.startswith(b"%PDF-")
    if shutil.which("pdftotext") is None:
        pytest.skip("poppler-utils (pdftotext) not installed")
    (tmp_path / "report.pdf").write_bytes(r.content)
    text = " ".join(subprocess.run(["pdftotext", str(tmp_path / "report.pdf"), "-"], check=True,
                                   capture_output=True, text=True).stdout.split())
    assert results["case_name"] in text and results["case_sha256"] in text.replace(" ", "")
    acceleration = results["checks"]["items"][0]
    assert acceleration["status"] == "fail" and f"midspan, {acceleration['train']} FAIL" in text
    assert "3 speeds from 90 m/s (324 km/h) to 96 m/s (345.6 km/h)" in text
    again = service.client.get(f"/v1/jobs/{job_id}/report.pdf")
    assert again.content == r.content  # a succeeded job's report is final


def test_the_spreadsheet_of_a_job(service, envelope_job):  # noqa: F811
    job_id, results = envelope_job
    r = service.client.get(f"/v1/jobs/{job_id}/results.xlsx")
    assert r.status_code == 200, r.text
    assert r.headers["content-disposition"] == f'attachment; filename="{job_id}.xlsx"'
    book = load_workbook(io.BytesIO(r.content), read_only=True)
    assert book.sheetnames == ["summary", "results", "HSLM-A1", "AVE"]
    for sheet, document in (("results", results), ("AVE", results["per_train"]["AVE"])):
        rows = list(book[sheet].iter_rows(values_only=True))
        header, data = rows[0], rows[1:]
        assert [r[header.index("speed [km/h]")] for r in data] == pytest.approx([324.0, 334.8, 345.6])
        column = [r[header.index("midspan.acceleration.filtered_max_abs [m/s^2]")] for r in data]
        assert column == pytest.approx(document["monitors"]["midspan"]["acceleration"]["filtered_max_abs"],
                                       rel=1e-15)


def test_unfinished_and_unknown_jobs(service):  # noqa: F811
    job = service.post_job({"case": AVE})
    assert service.client.delete(f"/v1/jobs/{job['id']}").status_code == 202  # cancelled: never complete
    r = service.client.get(f"/v1/jobs/{job['id']}/report.pdf")
    assert r.status_code == 409 and "partial=true" in r.json()["detail"]
    partial = service.client.get(f"/v1/jobs/{job['id']}/results.xlsx", params={"partial": "true"})
    assert partial.status_code == 200 and partial.content.startswith(b"PK")
    for route in ("report.pdf", "results.xlsx"):
        assert service.client.get(f"/v1/jobs/nope/{route}").status_code == 404


def envelope_variant(label: str, damping: float) -> dict:
    """The case of a variant of :data:`STUDY`: its label in the name, its damping, the study's speeds."""
    bridges = [{**ENVELOPE["bridges"][0], "damping_ratio": damping}]
    return {**ENVELOPE, "name": f"{ENVELOPE['name']} [{label}]", "bridges": bridges,
            "analysis": {**ENVELOPE["analysis"], "speeds": SPEEDS}}


STUDY = {"name": "HSLM-A1 and the AVE, deck damping", "base": ENVELOPE, "speeds": SPEEDS,
         "variations": [{"label": "ζ = 1 %", "set": {"bridges[0].damping_ratio": 0.01}},
                        {"label": "ζ = 2 %", "set": {}}]}


def test_a_study_whose_variants_are_envelopes(service, tmp_path):  # noqa: F811
    r = service.client.post("/v1/studies", json=STUDY)
    assert r.status_code == 202, r.text
    study_id = r.json()["id"]
    assert r.json()["progress"]["total"] == 2 * 2 * 3  # variants × trains × speeds
    done = wait_for(lambda: (s := service.client.get(f"/v1/studies/{study_id}").json())["status"]
                    in ("succeeded", "failed") and s, 180, "the study", interval=0.5)
    assert done["status"] == "succeeded", done
    comparison = service.client.get(f"/v1/studies/{study_id}/comparison").json()
    for variant, (label, damping) in zip(comparison["variants"], (("ζ = 1 %", 0.01), ("ζ = 2 %", 0.02))):
        assert variant["results"]["envelope"]["trains"] == ["HSLM-A1", "AVE"]
        assert_same_results(variant["results"], reference(envelope_variant(label, damping), SPEEDS))
    png = service.client.get(f"/v1/studies/{study_id}/plots/midspan-displacement-dmf.png")
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG")

    path = tmp_path / "study.json"  # the same study on the command line
    path.write_text(json.dumps(STUDY), encoding="utf-8")
    run = subprocess.run([sys.executable, "-m", "ttbi", "study", str(path), "--out", str(tmp_path / "out")],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    written = json.loads((tmp_path / "out" / "comparison.json").read_text())
    for variant, (label, damping) in zip(written["variants"], (("ζ = 1 %", 0.01), ("ζ = 2 %", 0.02))):
        results = json.loads((tmp_path / "out" / variant["folder"] / "results.json").read_text())
        assert_same_results(results, reference(envelope_variant(label, damping), SPEEDS))
