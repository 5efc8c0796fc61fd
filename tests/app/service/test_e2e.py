"""End to end over real HTTP: uvicorn, Celery workers and Redis as real processes, on SQLite and PostgreSQL.

One service per database (module scope): the API and two workers of one pool process each.
"""

from __future__ import annotations

import csv
import io
import xml.etree.ElementTree as ET
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from .support import (
    EX1,
    SHARED_REDIS,
    VERIFICATION,
    VERIFICATION_SPEEDS,
    Service,
    assert_same_results,
    block_rows,
    reference,
    stored_speed_rows,
    wait_for,
)


@pytest.fixture(scope="module")
def service(database_url, tmp_path_factory):
    svc = Service(database_url, f"{SHARED_REDIS}/0", tmp_path_factory.mktemp("logs"))
    try:
        svc.start_api()
        svc.start_worker("w1")
        svc.start_worker("w2")
        yield svc
    finally:
        svc.close()


def test_health_reports_database_and_broker_without_secrets(service, database_url):
    r = service.client.get("/health")
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["status"] == "ok" and body["database"]["ok"] and body["broker"]["ok"]
    assert body["database"]["backend"] in ("sqlite", "postgresql")
    assert database_url.split("///")[-1] not in r.text and "redis://" not in r.text and "127.0.0.1" not in r.text


def test_sweep_matches_the_cli_and_downloads_parse(service):
    case = service.client.post("/v1/cases", json=VERIFICATION)
    assert case.status_code == 201, case.text
    job = service.post_job({"case_id": case.json()["id"], "speeds": VERIFICATION_SPEEDS})
    assert job["status"] == "queued" and job["progress"] == {"done": 0, "total": 8}
    done = service.wait_job(job["id"], timeout=60)
    assert done["status"] == "succeeded", done
    assert done["progress"] == {"done": 8, "total": 8} and done["finished_at"] >= done["started_at"]

    assert_same_results(service.results(job["id"]), reference(VERIFICATION, VERIFICATION_SPEEDS))

    r = service.client.get(f"/v1/jobs/{job['id']}/results.csv")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(r.text)))
    assert rows[0][0] == "speed [m/s]" and len(rows) == 9
    assert [float(row[0]) for row in rows[1:]] == [90.0 + i for i in range(8)]

    png = service.client.get(f"/v1/jobs/{job['id']}/plots/bridge_mid-displacement-dmf.png")
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG\r\n\x1a\n")
    svg = service.client.get(f"/v1/jobs/{job['id']}/plots/bridge_mid-moment-peak.svg")
    assert svg.status_code == 200 and svg.headers["content-type"] == "image/svg+xml"
    assert ET.fromstring(svg.content).tag.endswith("svg")
    assert service.client.get(f"/v1/jobs/{job['id']}/plots/nowhere-displacement-dmf.png").status_code == 404


def test_partial_results_grow_while_running_then_409_without_partial(service, database_url):
    job = service.post_job({"case": EX1, "speeds": {"start": 60.0, "stop": 74.0, "step": 2.0}})
    running = service.wait_job(job["id"], 60, statuses=("running", "succeeded"))
    if running["status"] == "running":
        r = service.client.get(f"/v1/jobs/{job['id']}/results")
        assert r.status_code == 409 and "partial=true" in r.json()["detail"]
        partial = service.client.get(f"/v1/jobs/{job['id']}/results", params={"partial": "true"}).json()
        assert partial["speeds"] == sorted(partial["speeds"]) and len(partial["speeds"]) < 8
    done = service.wait_job(job["id"], 90)
    assert done["status"] == "succeeded" and len(stored_speed_rows(database_url, job["id"])) == 8


def test_cancel_stops_a_running_job_and_stays_cancelled(service, database_url):
    job = service.post_job({"case": EX1, "speeds": {"start": 10.0, "stop": 200.0, "step": 2.0}})  # 96 speeds
    wait_for(lambda: service.job(job["id"])["progress"]["done"] >= 1, 60, "the first speed")
    r = service.client.delete(f"/v1/jobs/{job['id']}")
    assert r.status_code == 202 and r.json()["status"] == "cancelled"
    # a running block stores no speed after the cancel and lets go at its next speed (cancelled, or done if it
    # had finished): once none runs, nothing can store a speed of the job any more
    wait_for(lambda: all(b["state"] != "running" for b in block_rows(database_url, job["id"])), 60,
             "the running blocks to stop")
    count = len(stored_speed_rows(database_url, job["id"]))
    assert 1 <= count < 96
    assert {b["state"] for b in block_rows(database_url, job["id"])} <= {"cancelled", "done"}
    after = service.job(job["id"])
    assert after["status"] == "cancelled" and after["finished_at"]
    assert service.client.delete(f"/v1/jobs/{job['id']}").status_code == 202  # cancelling again: no change
    assert service.client.get(f"/v1/jobs/{job['id']}/results").status_code == 409


def test_twenty_jobs_posted_at_once_all_complete_correctly(service):
    expected = reference(VERIFICATION, VERIFICATION_SPEEDS)

    def post(_):
        with httpx.Client(base_url=service.url, timeout=60) as client:
            r = client.post("/v1/jobs", json={"case": VERIFICATION, "speeds": VERIFICATION_SPEEDS})
            assert r.status_code == 202, r.text
            return r.json()["id"]

    with ThreadPoolExecutor(20) as pool:
        ids = list(pool.map(post, range(20)))
    assert len(set(ids)) == 20
    for job_id in ids:
        assert service.wait_job(job_id, timeout=120)["status"] == "succeeded"
        assert_same_results(service.results(job_id), expected)


def test_a_convergence_check_runs_after_the_sweep_and_matches_the_cli(service):
    """The case asks for a convergence check: the workers solve the sweep, then (sent by the reaper) the
    governing speed at Δt/2 and at l/2; the job succeeds with the block ``ttbi sweep`` writes."""
    case = {**VERIFICATION, "analysis": {**VERIFICATION["analysis"], "convergence_check": True}}
    speeds = {"start": 90.0, "stop": 96.0, "step": 3.0}
    job = service.post_job({"case": case, "speeds": speeds})
    done = service.wait_job(job["id"], timeout=60)
    assert done["status"] == "succeeded" and done["progress"] == {"done": 3, "total": 3}, done
    got = service.results(job["id"])
    assert_same_results(got, reference(case, speeds))  # the convergence block included
    assert [run["speed"] for run in got["convergence"]["runs"]] == [96.0] and got["convergence"]["passed"]
