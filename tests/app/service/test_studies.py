"""Parametric studies (``/v1/studies``): one job per variant, followed as one study, compared as JSON and
overlay plots.  End to end over real HTTP with a worker (SQLite and PostgreSQL), and in-process (TestClient,
broker down) for validation and access control."""

from __future__ import annotations

import copy
import io
import xml.etree.ElementTree as ET

from conftest import case_dict
from sqlalchemy import func, select

import solver
from app.core.config import get_settings
from app.core.db import CaseRow, JobRow, StudyJobRow, StudyRow, session_scope
from solver import study as studies

from .support import VERIFICATION, assert_same_results, reference, wait_for
from .test_api import TOKEN_A, TOKEN_B, make_client  # noqa: F401  (the in-process client fixture)
from .test_e2e import service  # noqa: F401  (the API and two workers, once per database)

SPEEDS = {"start": 90.0, "stop": 92.0, "step": 1.0}
DAMPING = [0.0, 0.02, 0.04]
STUDY = {"name": "verification bridge damping", "base": VERIFICATION, "speeds": SPEEDS,
         "variations": [{"label": f"ζ = {z:g}", "set": {"bridges[0].damping_ratio": z}} for z in DAMPING]}


def variant_case(z: float) -> dict:
    """The case of the variant ζ = z: the study sets its damping, its name and its speeds (which the results,
    carrying the case as run, show)."""
    case = copy.deepcopy(VERIFICATION)
    case["bridges"][0]["damping_ratio"] = z
    case["name"] = f"{VERIFICATION['name']} [ζ = {z:g}]"
    case["analysis"]["speeds"] = SPEEDS
    return case


def test_study_fans_out_and_compares_to_run_sweep(service):  # noqa: F811
    r = service.client.post("/v1/studies", json=STUDY)
    assert r.status_code == 202, r.text
    study = r.json()
    assert r.headers["location"] == f"/v1/studies/{study['id']}"
    assert [v["label"] for v in study["variants"]] == ["ζ = 0", "ζ = 0.02", "ζ = 0.04"]
    assert study["progress"]["total"] == 9 and len({v["job"]["id"] for v in study["variants"]}) == 3

    done = wait_for(lambda: (s := service.client.get(f"/v1/studies/{study['id']}").json())["status"]
                    in ("succeeded", "failed") and s, 90, "the study", interval=0.3)
    assert done["status"] == "succeeded" and done["progress"] == {"done": 9, "total": 9}
    assert all(v["job"]["status"] == "succeeded" for v in done["variants"])

    comparison = service.client.get(f"/v1/studies/{study['id']}/comparison").json()
    assert comparison["labels"] == ["ζ = 0", "ζ = 0.02", "ζ = 0.04"]
    for variant, z in zip(comparison["variants"], DAMPING):
        assert_same_results(variant["results"], reference(variant_case(z), SPEEDS))
    names = [f["name"] for f in comparison["figures"]]
    assert "bridge_mid-displacement-dmf" in names and "bridge_mid-acceleration-max_abs" in names

    svg = service.client.get(f"/v1/studies/{study['id']}/plots/bridge_mid-displacement-dmf.svg")
    assert svg.status_code == 200 and svg.headers["content-type"] == "image/svg+xml"
    root = ET.fromstring(svg.content)
    ns = "{http://www.w3.org/2000/svg}"
    in_legend = {g.get("id") for legend in root.iter(f"{ns}g") if (legend.get("id") or "").startswith("legend")
                 for g in legend.iter(f"{ns}g")}
    curves = [g.get("id") for g in root.iter(f"{ns}g") if (g.get("id") or "").startswith("line2d")
              and any(len((p.get("d") or "").split("L")) == 3 for p in g.iter(f"{ns}path"))]
    assert len([c for c in curves if c not in in_legend]) == 3, curves  # one curve of three speeds per variant
    assert len([c for c in curves if c in in_legend]) == 3  # and a legend entry for each
    assert all(label in svg.text for label in comparison["labels"])
    png = service.client.get(f"/v1/studies/{study['id']}/plots/bridge_mid-moment-max.png")
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG\r\n\x1a\n")
    from PIL import Image
    assert Image.open(io.BytesIO(png.content)).size[0] > 100
    assert service.client.get(f"/v1/studies/{study['id']}/plots/nowhere-displacement-dmf.png").status_code == 404

    listed = service.client.get("/v1/studies").json()
    assert study["id"] in [s["id"] for s in listed["data"]]


def test_example_studies_are_listed_and_valid(service):  # noqa: F811
    r = service.client.get("/v1/studies/examples")
    assert r.status_code == 200
    examples = {e["id"]: e for e in r.json()["data"]}
    assert set(examples) == {"lou2007-ex1-vehicle-models", "lou2007-ex2-bridge-models", "lou2007-ex3-damping"}
    for example in examples.values():
        _, variants = studies.expand(example["study"])
        assert len(variants) == len(example["study"]["variations"])
    _, ex3 = studies.expand(examples["lou2007-ex3-damping"]["study"])
    assert [v["document"]["bridges"][0]["damping_ratio"] for v in ex3] == DAMPING
    _, ex2 = studies.expand(examples["lou2007-ex2-bridge-models"]["study"])
    assert [len(v["document"]["bridges"]) for v in ex2] == [1, 3]
    _, ex1 = studies.expand(examples["lou2007-ex1-vehicle-models"]["study"])
    # each variant is the shipped example case of the paper, but for its name
    shipped = {"lou2007-ex1-vehicle-models": ["lou2007-ex1-full", "lou2007-ex1-half"],
               "lou2007-ex2-bridge-models": ["lou2007-ex1-full", "lou2007-ex2-simple-spans"],
               "lou2007-ex3-damping": ["lou2007-ex3-damping-0.00", "lou2007-ex3-damping-0.02",
                                       "lou2007-ex3-damping-0.04"]}
    for (example, names), variants in zip(shipped.items(), (ex1, ex2, ex3)):
        for name, variant in zip(names, variants, strict=True):
            expected = solver.parse_case(case_dict(name)).model_dump(mode="json")
            assert {**variant["document"], "name": ""} == {**expected, "name": ""}, (example, name)


def count(model) -> int:
    with session_scope(get_settings()) as session:
        return session.scalar(select(func.count()).select_from(model))


def test_a_bad_variant_is_named_and_nothing_is_stored(make_client):  # noqa: F811
    client = make_client()
    bad = copy.deepcopy(STUDY)
    bad["variations"][1]["set"] = {"bridges[0].damping_ratio": -0.5}
    bad["variations"][2]["set"] = {"bridges[2].E": 1.0}
    r = client.post("/v1/studies", json=bad)
    assert r.status_code == 422, r.text
    paths = [e["path"] for e in r.json()["errors"]]
    assert paths == ["$.variations[1].case.bridges[0].damping_ratio", '$.variations[2].set["bridges[2].E"]']
    assert "variant 1 (ζ = 0.02)" in r.json()["detail"]
    assert [count(m) for m in (StudyRow, StudyJobRow, JobRow, CaseRow)] == [0, 0, 0, 0]
    for body in ({**STUDY, "variations": []}, {**STUDY, "base_example": "lou2007-ex1-full"},
                 {**STUDY, "base": None, "base_case_id": "nope"}, [1]):
        assert client.post("/v1/studies", json=body).status_code == 422
    assert count(JobRow) == 0
    assert client.get("/v1/studies/0123456789abcdef0123456789abcdef").status_code == 404
    assert client.get("/v1/studies/0123456789abcdef0123456789abcdef/comparison").status_code == 404


def test_studies_of_a_stored_case_and_access_control(make_client):  # noqa: F811
    client = make_client(TTBI_API_TOKENS=f"{TOKEN_A},{TOKEN_B}", TTBI_MAX_ACTIVE_JOBS_PER_TOKEN="4")
    a, b = {"Authorization": f"Bearer {TOKEN_A}"}, {"Authorization": f"Bearer {TOKEN_B}"}
    assert client.post("/v1/studies", json=STUDY).status_code == 401
    case_id = client.post("/v1/cases", json=VERIFICATION, headers=a).json()["id"]
    by_id = {**{k: v for k, v in STUDY.items() if k != "base"}, "base_case_id": case_id}
    assert client.post("/v1/studies", json=by_id, headers=b).status_code == 422  # not b's case
    r = client.post("/v1/studies", json=by_id, headers={**a, "Idempotency-Key": "study-1"})
    assert r.status_code == 202, r.text
    study = r.json()
    assert study["status"] == "queued"
    again = client.post("/v1/studies", json=by_id, headers={**a, "Idempotency-Key": "study-1"})
    assert again.status_code == 202 and again.json()["id"] == study["id"] and count(JobRow) == 3
    other = client.post("/v1/studies", json={**by_id, "name": "other"}, headers={**a, "Idempotency-Key": "study-1"})
    assert other.status_code == 422 and "different request" in other.json()["detail"]
    for path in (f"/v1/studies/{study['id']}", f"/v1/studies/{study['id']}/comparison"):
        assert client.get(path, headers=b).status_code == 404
    assert client.get(f"/v1/studies/{study['id']}", headers=a).status_code == 200
    assert client.get(f"/v1/studies/{study['id']}/comparison", headers=a).status_code == 409
    assert client.get("/v1/studies", headers=b).json()["count"] == 0
    assert client.get("/v1/studies", headers=a).json()["count"] == 1
    capped = client.post("/v1/studies", json=by_id, headers=a)  # 3 active + 3 more > 4
    assert capped.status_code == 429 and count(StudyRow) == 1 and count(JobRow) == 3
    assert client.delete(f"/v1/studies/{study['id']}", headers=b).status_code == 404
    cancelled = client.delete(f"/v1/studies/{study['id']}", headers=a).json()
    assert cancelled["status"] == "cancelled" and {v["job"]["status"] for v in cancelled["variants"]} == {"cancelled"}


def test_cli_study_writes_each_variant_and_the_overlays(tmp_path):
    import json
    import subprocess
    import sys

    from .support import ROOT
    study = tmp_path / "study.json"
    study.write_text(json.dumps({**STUDY, "variations": STUDY["variations"][::2]}), encoding="utf-8")
    run = subprocess.run([sys.executable, "-m", "ttbi", "study", str(study), "--out", str(tmp_path / "out")],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    comparison = json.loads((tmp_path / "out" / "comparison.json").read_text())
    assert comparison["labels"] == ["ζ = 0", "ζ = 0.04"]
    for variant, z in zip(comparison["variants"], (0.0, 0.04)):
        results = json.loads((tmp_path / "out" / variant["folder"] / "results.json").read_text())
        assert_same_results(results, reference(variant_case(z), SPEEDS))
        assert (tmp_path / "out" / variant["folder"] / "results.csv").is_file()
    for name in comparison["figures"]:
        assert ET.parse(tmp_path / "out" / "figures" / f"{name}.svg").getroot().tag.endswith("svg")
        assert (tmp_path / "out" / "figures" / f"{name}.png").read_bytes().startswith(b"\x89PNG")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**STUDY, "variations": [{"label": "x", "set": {"bridges[0].E": -1}}]}))
    run = subprocess.run([sys.executable, "-m", "ttbi", "study", str(bad), "--out", str(tmp_path / "bad")],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 2 and "$.variations[0].case.bridges[0].E" in run.stderr


def test_setters_and_the_aggregated_status():
    from app.service.studies import aggregate

    doc = {"bridges": [{"spans": [30.0], "E": 1.0}], "track": None, "vehicle": {"model": "full"}}
    assert studies.apply_set(doc, "bridges[-1].E", 2.0) is None and doc["bridges"][0]["E"] == 2.0
    assert studies.apply_set(doc, "bridges", [{"spans": [10.0]}] * 2) is None and len(doc["bridges"]) == 2
    assert studies.apply_set(doc, "vehicle.new_optional", 1) is None and doc["vehicle"]["new_optional"] == 1
    assert studies.apply_set(doc, "track.rail.E", 1) == "the case has no 'track'"
    assert studies.apply_set(doc, "vehicle[0]", 1) == "$.vehicle is not a list"
    assert studies.apply_set(doc, "bridges[2].E", 1) == "$.bridges has 2 elements: no index 2"
    assert studies.apply_set(doc, "[0]", 1) is not None and studies.apply_set(doc, "a b", 1) is not None
    assert aggregate(["queued", "queued"]) == "queued"
    assert aggregate(["succeeded", "queued"]) == aggregate(["running", "queued"]) == "running"
    assert aggregate(["succeeded", "failed", "cancelled"]) == "failed"
    assert aggregate(["succeeded", "cancelled"]) == "cancelled"
    assert aggregate(["succeeded"] * 3) == "succeeded"
