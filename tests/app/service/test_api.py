"""The API in-process (TestClient), with the broker down: validation, limits, ids, paging, idempotency,
access control, CSV and SVG safety.  Blocks are run in-process by the plain task function where a test
needs results; the real worker is tested in test_e2e.py and test_faults.py."""

from __future__ import annotations

import csv
import io
import logging
import xml.etree.ElementTree as ET

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from app.core.config import Settings, get_settings
from app.core.db import BlockRow, CaseRow, JobRow, session_scope
from app.main import create_app
from app.service.results import guard_cell, safe_csv
from worker.blocks import run_block

from .support import VERIFICATION, VERIFICATION_SPEEDS, free_port

TWO_SPEEDS = {"start": 90.0, "stop": 91.0, "step": 1.0}
TOKEN_A, TOKEN_B = "a" * 24, "b" * 24


@pytest.fixture
def make_client(tmp_path, monkeypatch):
    clients = []

    def make(**env: str) -> TestClient:
        monkeypatch.setenv("TTBI_DATABASE_URL", f"sqlite:///{tmp_path / 'api.sqlite3'}")
        monkeypatch.setenv("TTBI_BROKER_URL", f"redis://127.0.0.1:{free_port()}/0")  # nothing listens: down
        monkeypatch.setenv("TTBI_REAPER_INTERVAL", "600")
        monkeypatch.delenv("TTBI_API_TOKENS", raising=False)
        for key, value in env.items():
            monkeypatch.setenv(key, value)
        get_settings.cache_clear()
        client = TestClient(create_app())
        client.__enter__()
        clients.append(client)
        return client

    yield make
    for client in clients:
        client.__exit__(None, None, None)
    get_settings.cache_clear()


@pytest.fixture
def client(make_client) -> TestClient:
    return make_client()


def count(model) -> int:
    with session_scope(get_settings()) as session:
        return session.scalar(select(func.count()).select_from(model))


def run_blocks(job_id: str) -> None:
    """Run every block of the job here, as a worker would."""
    settings = get_settings()
    with session_scope(settings) as session:
        ids = session.scalars(select(BlockRow.id).where(BlockRow.job_id == job_id)).all()
    for block_id in ids:
        assert run_block(settings, block_id, f"task-{block_id}") == "done"


def bad_case() -> dict:
    case = {**VERIFICATION, "train": {**VERIFICATION["train"], "n_vehicles": 0}}
    case["bridges"] = [{**VERIFICATION["bridges"][0], "spans": [32.0, -4.0]}]
    return case


def test_invalid_case_gives_422_with_paths_and_sentences_and_stores_nothing(client):
    r = client.post("/v1/cases", json=bad_case())
    assert r.status_code == 422
    errors = {e["path"]: e["msg"] for e in r.json()["errors"]}
    assert "$.bridges[0].spans[1]" in errors and "$.train.n_vehicles" in errors
    assert all(isinstance(m, str) and len(m.split()) >= 3 for m in errors.values())
    assert "$.bridges[0].spans[1]" in r.json()["detail"]
    r = client.post("/v1/jobs", json={"case": bad_case()})
    assert r.status_code == 422
    assert {"$.case.bridges[0].spans[1]", "$.case.train.n_vehicles"} <= {e["path"] for e in r.json()["errors"]}
    assert count(CaseRow) == count(JobRow) == count(BlockRow) == 0


@pytest.mark.parametrize("body, path, words", [
    ({"case_id": "x", "case": VERIFICATION}, "$", "exactly one"),
    ({}, "$", "exactly one"),
    ({"case": VERIFICATION, "speeds": {"start": -1.0, "stop": 2.0, "step": 1.0}}, "$.speeds.start", "greater than"),
    ({"case": VERIFICATION, "speeds": {"start": 5.0, "stop": 2.0, "step": 1.0}}, "$.speeds.stop", "below start"),
    ({"case": VERIFICATION, "colour": "red"}, "$.colour", "unknown field"),
    ([1, 2], "$", "JSON object"),
])
def test_bad_job_requests(client, body, path, words):
    r = client.post("/v1/jobs", json=body)
    assert r.status_code == 422, r.text
    assert any(e["path"] == path and words in e["msg"] for e in r.json()["errors"]), r.json()


def test_malformed_json(client):
    r = client.post("/v1/cases", content=b'{"name": ', headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["errors"][0]["path"] == "$"
    assert "malformed JSON" in r.json()["errors"][0]["msg"]


def test_bodies_over_the_limit_get_413(make_client):
    client = make_client(TTBI_MAX_BODY_BYTES="5000")
    big = {**VERIFICATION, "name": "x" * 6000}
    assert client.post("/v1/cases", json=big).status_code == 413
    chunks = (b"x" * 1000 for _ in range(10))  # no Content-Length: counted as it streams
    r = client.post("/v1/cases", content=chunks, headers={"content-type": "application/json"})
    assert r.status_code == 413 and "5000 bytes" in r.json()["detail"]
    assert client.post("/v1/cases", json=VERIFICATION).status_code == 201
    assert count(CaseRow) == 1


def test_jobs_over_the_size_limit_are_refused_with_the_limit(make_client):
    client = make_client(TTBI_MAX_JOB_SIZE="1e6")  # the verification case: 50 DOF × 2000 steps per speed
    assert client.post("/v1/jobs", json={"case": VERIFICATION, "speeds": VERIFICATION_SPEEDS}).status_code == 202
    r = client.post("/v1/jobs", json={"case": VERIFICATION})  # 101 speeds
    assert r.status_code == 422
    msg = r.json()["errors"][0]["msg"]
    assert "limit of 1e+06" in msg and "TTBI_MAX_JOB_SIZE" in msg and "101 speeds" in msg
    assert count(JobRow) == 1


def test_unknown_ids_are_404(client):
    assert client.get("/v1/cases/nope").json() == {"detail": "Case not found"}
    for path in ("/v1/jobs/nope", "/v1/jobs/nope/results", "/v1/jobs/nope/results.csv",
                 "/v1/jobs/nope/plots/bridge_mid-displacement-dmf.png"):
        r = client.get(path)
        assert r.status_code == 404 and r.json() == {"detail": "Job not found"}, path
    assert client.delete("/v1/jobs/nope").status_code == 404
    assert client.post("/v1/jobs", json={"case_id": "nope"}).json() == {"detail": "Case not found"}


def test_broker_down_accepts_queued_jobs_listed_newest_first_with_paging(client):
    health = client.get("/health")
    assert health.status_code == 503 and health.json()["broker"]["ok"] is False
    assert "redis://" not in health.text and "127.0.0.1" not in health.text and "api.sqlite3" not in health.text
    case_id = client.post("/v1/cases", json=VERIFICATION).json()["id"]
    ids = [client.post("/v1/jobs", json={"case_id": case_id, "speeds": TWO_SPEEDS}).json()["id"] for _ in range(3)]
    with session_scope(get_settings()) as session:
        assert set(session.scalars(select(BlockRow.state))) == {"pending"}  # left for the reaper
    page = client.get("/v1/jobs", params={"limit": 2}).json()
    assert page["count"] == 3 and [j["id"] for j in page["data"]] == ids[::-1][:2]
    assert [j["id"] for j in client.get("/v1/jobs", params={"limit": 2, "offset": 2}).json()["data"]] == ids[:1]
    assert client.get("/v1/jobs", params={"limit": 0}).status_code == 422


def test_idempotency_key_returns_the_same_job(client):
    body = {"case": VERIFICATION, "speeds": TWO_SPEEDS}
    first = client.post("/v1/jobs", json=body, headers={"Idempotency-Key": "k-1"})
    again = client.post("/v1/jobs", json=body, headers={"Idempotency-Key": "k-1"})
    assert first.status_code == again.status_code == 202 and first.json()["id"] == again.json()["id"]
    assert again.headers["location"] == f"/v1/jobs/{first.json()['id']}"
    other = client.post("/v1/jobs", json={**body, "speeds": VERIFICATION_SPEEDS}, headers={"Idempotency-Key": "k-1"})
    assert other.status_code == 422 and "different request" in other.json()["detail"]
    assert client.post("/v1/jobs", json=body).json()["id"] != first.json()["id"]
    assert count(JobRow) == 2


def test_cancel_a_queued_job_and_terminal_states_are_final(client):
    job = client.post("/v1/jobs", json={"case": VERIFICATION, "speeds": TWO_SPEEDS}).json()
    r = client.delete(f"/v1/jobs/{job['id']}")
    assert r.status_code == 202 and r.json()["status"] == "cancelled"
    with session_scope(get_settings()) as session:
        assert set(session.scalars(select(BlockRow.state))) == {"cancelled"}
        block_id = session.scalar(select(BlockRow.id))
    assert run_block(get_settings(), block_id, "late").startswith("skipped: job is cancelled")
    assert client.get(f"/v1/jobs/{job['id']}").json()["status"] == "cancelled"
    assert client.get(f"/v1/jobs/{job['id']}/results").status_code == 409
    partial = client.get(f"/v1/jobs/{job['id']}/results", params={"partial": True}).json()
    assert partial["speeds"] == [] and partial["partial"] is True


def test_access_control(make_client, caplog):
    caplog.set_level(logging.DEBUG)
    client = make_client(TTBI_API_TOKENS=f"{TOKEN_A},{TOKEN_B}", TTBI_MAX_ACTIVE_JOBS_PER_TOKEN="2")
    a, b = {"Authorization": f"Bearer {TOKEN_A}"}, {"Authorization": f"Bearer {TOKEN_B}"}
    assert client.get("/health").status_code in (200, 503)  # open to all
    assert client.get("/v1/jobs").status_code == 401
    assert client.get("/v1/jobs", headers={"Authorization": "Bearer " + "c" * 24}).status_code == 401
    assert client.get("/v1/jobs", headers={"Authorization": TOKEN_A}).status_code == 401  # no scheme
    case_id = client.post("/v1/cases", json=VERIFICATION, headers=a).json()["id"]
    job = client.post("/v1/jobs", json={"case_id": case_id, "speeds": TWO_SPEEDS}, headers=a).json()
    assert client.get(f"/v1/cases/{case_id}", headers=b).status_code == 404
    assert client.post("/v1/jobs", json={"case_id": case_id}, headers=b).status_code == 404
    for path in (f"/v1/jobs/{job['id']}", f"/v1/jobs/{job['id']}/results"):
        assert client.get(path, headers=b).status_code == 404
        assert client.get(path, headers=a).status_code in (200, 409)
    assert client.delete(f"/v1/jobs/{job['id']}", headers=b).status_code == 404
    assert client.get("/v1/jobs", headers=b).json()["count"] == 0
    assert client.get("/v1/jobs", headers=a).json()["count"] == 1
    assert client.post("/v1/jobs", json={"case_id": case_id, "speeds": TWO_SPEEDS}, headers=a).status_code == 202
    capped = client.post("/v1/jobs", json={"case_id": case_id, "speeds": TWO_SPEEDS}, headers=a)
    assert capped.status_code == 429 and "at most 2" in capped.json()["detail"]
    assert client.post("/v1/jobs", json={"case": VERIFICATION, "speeds": TWO_SPEEDS}, headers=b).status_code == 202
    logged = "\n".join(r.getMessage() for r in caplog.records)
    assert TOKEN_A not in logged and TOKEN_B not in logged and "2 bearer token(s)" in logged


def test_open_mode_says_so_and_short_tokens_are_refused(make_client, caplog):
    caplog.set_level(logging.WARNING)
    make_client()
    assert "TTBI_API_TOKENS is not set: the API is open" in caplog.text
    with pytest.raises(ValueError, match="shorter than 16"):
        Settings(api_tokens="short,also-short")
    with pytest.raises(ValueError, match="VISIBILITY_TIMEOUT"):
        Settings(task_time_limit=100, visibility_timeout=50)
    with pytest.raises(ValueError, match="LEASE_SECONDS must exceed TTBI_STORE_INTERVAL"):
        Settings(lease_seconds=0.5, store_interval=0.5)


def test_results_csv_and_svg_are_safe(client):
    formula = {**VERIFICATION, "monitors": [{"name": "-1", "on": "bridge", "x": 16.0}]}
    refused = client.post("/v1/jobs", json={"case": formula, "speeds": TWO_SPEEDS})
    assert refused.status_code == 422  # a monitor name (a CSV header) cannot start a formula
    assert any(e["path"].endswith("monitors[0].name") for e in refused.json()["errors"])
    case = {**VERIFICATION, "name": '<script>alert("x")</script> & <b>bold</b>',
            "monitors": [{"name": "mid", "on": "bridge", "x": 16.0}]}
    job = client.post("/v1/jobs", json={"case": case, "speeds": TWO_SPEEDS}).json()
    run_blocks(job["id"])
    assert client.get(f"/v1/jobs/{job['id']}").json()["status"] == "succeeded"
    rows = list(csv.reader(io.StringIO(client.get(f"/v1/jobs/{job['id']}/results.csv").text)))
    assert not [h for h in rows[0] if h[:1] in "=+-@"]
    assert any(cell.startswith("-") and float(cell) < 0 for cell in rows[1])  # numbers stay numbers
    svg = client.get(f"/v1/jobs/{job['id']}/plots/mid-displacement-dmf.svg")
    assert svg.status_code == 200
    root = ET.fromstring(svg.content)
    assert not [e for e in root.iter() if e.tag.split("}")[-1] in ("script", "b")]
    assert "<script>" not in svg.text and "&lt;script&gt;" in svg.text


def test_guard_cell():
    assert [guard_cell(c) for c in ("=1+2", "+SUM(A1)", "-2+3", "@x", "\tx", "-0.5", "+1e-3", "12", "a=b")] == \
        ["'=1+2", "'+SUM(A1)", "'-2+3", "'@x", "'\tx", "-0.5", "+1e-3", "12", "a=b"]
    assert safe_csv('h,=cmd\n-1.5,"=2"\n') == "h,'=cmd\n-1.5,'=2\n"


def test_openapi_and_docs(client):
    assert client.get("/docs").status_code == 200
    spec = client.get("/openapi.json").json()
    assert {"/v1/cases", "/v1/jobs", "/v1/jobs/{job_id}/results", "/health"} <= set(spec["paths"])
    assert {"Case", "JobCreate", "SpeedRange"} <= set(spec["components"]["schemas"])
    body = spec["paths"]["/v1/jobs"]["post"]["requestBody"]["content"]["application/json"]["schema"]
    assert body == {"$ref": "#/components/schemas/JobCreate"}


def test_a_list_of_trains_is_accepted_as_an_envelope_job(client):
    """An envelope over trains is a case like any other: stored, and a job of trains × speeds speed indices
    (its results are checked end to end in test_envelope); a study's variants may be envelopes too."""
    case = {k: v for k, v in VERIFICATION.items() if k not in ("vehicle", "train", "monitors")}
    case["trains"] = [{"library": "HSLM-A1"}, {"library": "HSLM-A2"}]
    r = client.post("/v1/cases", json=case)
    assert r.status_code == 201, r.text
    assert [t["library"] for t in r.json()["case"]["trains"]] == ["HSLM-A1", "HSLM-A2"]
    r = client.post("/v1/jobs", json={"case_id": r.json()["id"], "speeds": VERIFICATION_SPEEDS})
    assert r.status_code == 202, r.text
    assert r.json()["progress"] == {"done": 0, "total": 16} and len(r.json()["speeds"]) == 8
    study = {"name": "envelope study", "base": case, "speeds": {"start": 90.0, "stop": 91.0, "step": 1.0},
             "variations": [{"label": "a", "set": {"bridges[0].damping_ratio": 0.01}}]}
    r = client.post("/v1/studies", json=study)
    assert r.status_code == 202, r.text
    assert r.json()["variants"][0]["job"]["progress"] == {"done": 0, "total": 4}  # 2 trains × 2 speeds
