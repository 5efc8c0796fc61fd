"""Hardening of the service over real HTTP with a real worker, on SQLite and PostgreSQL: concurrent reads do
not hang, sizes are refused before anything is built, the per-token cap is atomic, input never gives 500.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

from .support import (
    EX1_SLOW,
    PG_ADMIN,
    ROOT,
    SHARED_REDIS,
    SLOW_SPEEDS,
    VERIFICATION,
    Service,
    stored_speed_rows,
    wait_for,
)

TERMINAL = ("succeeded", "failed", "cancelled")

TOKEN = "t" * 32
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture(scope="module")
def service(database_url, tmp_path_factory):
    svc = Service(database_url, f"{SHARED_REDIS}/0", tmp_path_factory.mktemp("logs"), TTBI_API_TOKENS=TOKEN)
    try:
        svc.start_api()
        svc.start_worker("w1")
        yield svc
    finally:
        svc.close()


def _get(client: httpx.Client, path: str) -> tuple[int, float]:
    start = time.monotonic()
    status = client.get(path).status_code
    return status, time.monotonic() - start


def test_200_concurrent_status_reads_all_answer_and_health_meanwhile(service):
    job = service.post_job({"case": VERIFICATION, "speeds": {"start": 90, "stop": 91, "step": 1}}, headers=AUTH)
    health: list[tuple[int, float]] = []
    stop = threading.Event()
    client = httpx.Client(base_url=service.url, timeout=60, headers=AUTH, limits=httpx.Limits(max_connections=201))

    def poll_health():
        while not stop.is_set():
            health.append(_get(client, "/health"))
            time.sleep(0.2)

    poller = threading.Thread(target=poll_health)
    poller.start()
    try:
        with ThreadPoolExecutor(200) as pool:
            answers = list(pool.map(lambda _: _get(client, f"/v1/jobs/{job['id']}"), range(200)))
    finally:
        stop.set()
        poller.join()
        client.close()
    times = sorted(t for _, t in answers)
    print(f"200 reads: slowest {times[-1]:.1f} s, median {times[100]:.1f} s; health {health}")
    assert [s for s, _ in answers] == [200] * 200
    assert times[-1] < 45, "a status read waited more than 45 s"
    assert health and all(s == 200 and t < 15 for s, t in health), health


def peak_rss_mb(pid: int) -> float:
    """VmHWM: the most resident memory the process ever had [MB]."""
    line = next(x for x in open(f"/proc/{pid}/status") if x.startswith("VmHWM:"))
    return int(line.split()[1]) / 1024


FINE_MESH = {**VERIFICATION, "name": "fine mesh", "mesh": {"element_length": 0.032}}
MANY_STEPS = {**VERIFICATION, "name": "a million steps",
              "analysis": {**VERIFICATION["analysis"], "time_steps": 1_000_000}}


def test_a_fine_mesh_is_refused_from_the_case_alone_before_anything_is_built(service):
    before = peak_rss_mb(service.api.pid)
    start = time.monotonic()
    r = service.client.post("/v1/jobs", json={"case": FINE_MESH, "speeds": {"start": 90, "stop": 90, "step": 1}},
                            headers=AUTH)
    elapsed = time.monotonic() - start
    assert r.status_code == 422, r.text
    error = r.json()["errors"][0]
    assert error["path"] == "$.case.mesh.element_length" and "TTBI_MAX_MEMORY_BYTES" in error["msg"], error
    assert elapsed < 5, f"the refusal took {elapsed:.1f} s"
    assert peak_rss_mb(service.api.pid) - before < 50, "the API built something for a refused job"


def test_a_million_time_steps_is_refused_naming_the_field(service):
    r = service.client.post("/v1/jobs", json={"case": MANY_STEPS, "speeds": {"start": 90, "stop": 90, "step": 1}},
                            headers=AUTH)
    assert r.status_code == 422, r.text
    error = r.json()["errors"][0]
    assert error["path"] == "$.case.analysis.time_steps" and "GB" in error["msg"], error


def test_a_history_over_the_memory_limit_is_refused(service, tmp_path_factory, database_url):
    """A job accepted under a larger limit (another API's settings) cannot make this API solve a huge history."""
    big = Service(database_url, f"{SHARED_REDIS}/0", tmp_path_factory.mktemp("logs"), TTBI_API_TOKENS=TOKEN,
                  TTBI_MAX_MEMORY_BYTES="1e11", TTBI_MAX_JOB_SIZE="1e12")
    try:
        big.start_api()
        job = big.post_job({"case": MANY_STEPS, "speeds": {"start": 90, "stop": 90, "step": 1}}, headers=AUTH)
        big.client.delete(f"/v1/jobs/{job['id']}", headers=AUTH)
    finally:
        big.close()
    before = peak_rss_mb(service.api.pid)
    r = service.client.get(f"/v1/jobs/{job['id']}/history", params={"speed": 90}, headers=AUTH)
    assert r.status_code == 422, r.text
    assert "analysis.time_steps" in r.json()["errors"][0]["msg"]
    assert peak_rss_mb(service.api.pid) - before < 50


def test_the_per_token_cap_holds_under_40_simultaneous_posts(own_database_url, tmp_path_factory):
    """No worker: every accepted job stays queued, so exactly the cap's number is active."""
    capped = Service(own_database_url, f"{SHARED_REDIS}/0", tmp_path_factory.mktemp("logs"), TTBI_API_TOKENS="c" * 32,
                     TTBI_MAX_ACTIVE_JOBS_PER_TOKEN="8")
    headers = {"Authorization": f"Bearer {'c' * 32}"}
    body = {"case": VERIFICATION, "speeds": {"start": 90, "stop": 90, "step": 1}}
    try:
        capped.start_api()
        barrier = threading.Barrier(40)

        def post(_):
            with httpx.Client(base_url=capped.url, timeout=60, headers=headers) as client:
                barrier.wait()
                return client.post("/v1/jobs", json=body).status_code

        with ThreadPoolExecutor(40) as pool:
            codes = list(pool.map(post, range(40)))
        assert sorted(codes) == [202] * 8 + [429] * 32, codes
        listed = capped.client.get("/v1/jobs", params={"limit": 100}, headers=headers).json()
        assert listed["count"] == 8 and {j["status"] for j in listed["data"]} == {"queued"}
    finally:
        capped.close()


def _nested(depth: int) -> object:
    value: object = 1
    for _ in range(depth):
        value = [value]
    return value


@pytest.mark.parametrize("body, path", [
    pytest.param("[" * 1000 + "]" * 1000, "$", id="json-nested-1000"),
    pytest.param({"case": {**VERIFICATION, "name": "a\x00b"}}, "$.case.name", id="nul-in-name"),
    pytest.param({"case": {**VERIFICATION, "analysis": {**VERIFICATION["analysis"],
                                                        "speeds": {"start": 1, "stop": 1e308, "step": 1e-10}}}},
                 "$.case.analysis.speeds.step", id="speeds-overflow"),
    pytest.param({"case": {**VERIFICATION, "analysis": {**VERIFICATION["analysis"],
                                                        "speeds": {"start": 1e-300, "stop": 2, "step": 1}}}},
                 "$.case.analysis.speeds.start", id="speeds-tiny-start"),
])
def test_hostile_job_bodies_are_422_naming_the_field(service, body, path):
    content = body if isinstance(body, str) else json.dumps(body)
    r = service.client.post("/v1/jobs", content=content, headers={**AUTH, "Content-Type": "application/json"})
    assert r.status_code == 422, r.text
    paths = [e["path"] for e in r.json()["errors"]]
    assert any(p.startswith(path) for p in paths), paths
    assert all(len(e["msg"]) < 300 for e in r.json()["errors"]), "a message prints a huge number"


def test_a_lone_surrogate_and_a_deep_set_in_a_study_are_422(service):
    surrogate = '{"name": "s", "base_example": "lou2007-verification", "variations": [{"label": "\\ud800", "set": {}}]}'
    r = service.client.post("/v1/studies", content=surrogate, headers={**AUTH, "Content-Type": "application/json"})
    assert r.status_code == 422 and "surrogate" in r.text, r.text
    deep = {"name": "s", "base_example": "lou2007-verification",
            "variations": [{"label": "deep", "set": {"name": _nested(500)}}]}
    r = service.client.post("/v1/studies", json=deep, headers=AUTH)
    assert r.status_code == 422 and "levels deep" in r.text, r.text


def test_an_offset_beyond_64_bits_is_422(service):
    for path in ("/v1/jobs", "/v1/studies"):
        r = service.client.get(path, params={"offset": 2 ** 63}, headers=AUTH)
        assert r.status_code == 422, r.text


def test_a_body_that_is_not_json_by_its_content_type_is_415(service):
    r = service.client.post("/v1/jobs", content=json.dumps({"case": VERIFICATION}),
                            headers={**AUTH, "Content-Type": "text/plain"})
    assert r.status_code == 415, r.text


def _terminate_connections(database_url: str) -> int:
    """pg_terminate_backend on every connection to the service's database (the API's and the worker's)."""
    import psycopg
    name = database_url.rsplit("/", 1)[1]
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        return len(conn.execute("SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE datname = %s "
                                "AND pid <> pg_backend_pid()", (name,)).fetchall())


def test_a_postgresql_blip_delays_a_job_by_seconds_not_minutes(service, database_url):
    if not database_url.startswith("postgresql"):
        pytest.skip("a PostgreSQL blip")
    job = service.post_job({"case": EX1_SLOW, "speeds": SLOW_SPEEDS}, headers=AUTH)
    wait_for(lambda: service.job(job["id"], AUTH)["progress"]["done"] >= 2, 120, "the job to start")
    for _ in range(2):  # two drops, each a flap of ~2 s: connections killed again as soon as they are back
        for _ in range(8):
            _terminate_connections(database_url)
            time.sleep(0.25)
        time.sleep(1.0)
    last_drop = time.monotonic()
    done = wait_for(lambda: (j := _job_or_none(service, job["id"])) and j["status"] in TERMINAL and j, 60,
                    "the job to finish after the drops")
    assert done["status"] == "succeeded", done
    assert time.monotonic() - last_drop < 20, "the job waited long after the database was back"
    rows = stored_speed_rows(database_url, job["id"])
    assert sorted(k for k, _ in rows) == list(range(16))


def _job_or_none(service: Service, job_id: str) -> dict | None:
    """The job, or None while the API's own connections recover."""
    r = service.client.get(f"/v1/jobs/{job_id}", headers=AUTH)
    return r.json() if r.status_code == 200 else None


def test_schemathesis_finds_no_server_error(service):
    """Property-based requests from the OpenAPI schema (a few examples per operation): never a 5xx."""
    cli = Path(sys.executable).with_name("schemathesis")
    run = subprocess.run([str(cli), "run", f"{service.url}/openapi.json", "--checks", "not_a_server_error",
                          "--max-examples", "3", "--seed", "10", "--phases", "examples,fuzzing",
                          "--header", f"Authorization: Bearer {TOKEN}", "--request-timeout", "30"],
                         capture_output=True, text=True, timeout=150, cwd=service.logs)
    assert run.returncode == 0, run.stdout[-4000:]


def test_security_headers_on_json_and_svg_and_docs_offline_with_the_bearer_scheme(service):
    job = service.post_job({"case": VERIFICATION, "speeds": {"start": 90, "stop": 91, "step": 1}}, headers=AUTH)
    service.wait_job(job["id"], 120, headers=AUTH)
    for path in (f"/v1/jobs/{job['id']}", f"/v1/jobs/{job['id']}/plots/bridge_mid-displacement-dmf.svg"):
        r = service.client.get(path, headers=AUTH)
        assert r.status_code == 200, r.text
        assert r.headers["x-content-type-options"] == "nosniff" and r.headers["x-frame-options"] == "DENY"
        assert r.headers["referrer-policy"] == "no-referrer"
        assert "frame-ancestors" in r.headers["content-security-policy"]
    docs = service.client.get("/docs")
    assert docs.status_code == 200 and "https://" not in docs.text and "http://" not in docs.text
    for asset in ("swagger-ui-bundle.js", "swagger-ui.css"):
        assert service.client.get(f"/docs/assets/{asset}").status_code == 200
    schema = service.client.get("/openapi.json").json()
    assert schema["components"]["securitySchemes"]["bearer"]["scheme"] == "bearer"


def test_allowed_hosts_and_a_sqlite_lock_past_the_busy_timeout(own_database_url, tmp_path_factory):
    strict = Service(own_database_url, f"{SHARED_REDIS}/0", tmp_path_factory.mktemp("logs"),
                     TTBI_ALLOWED_HOSTS="127.0.0.1,localhost", TTBI_SQLITE_BUSY_TIMEOUT_MS="300")
    try:
        strict.start_api()
        assert strict.client.get("/health", headers={"Host": "rebound.example"}).status_code == 400
        assert strict.client.get("/health").status_code == 200
        if own_database_url.startswith("sqlite"):
            import sqlite3
            holder = sqlite3.connect(own_database_url.removeprefix("sqlite:///"), isolation_level=None)
            holder.execute("BEGIN IMMEDIATE")
            try:
                r = strict.client.post("/v1/cases", json=VERIFICATION)
            finally:
                holder.execute("ROLLBACK")
                holder.close()
            assert r.status_code == 503 and r.headers["retry-after"].isdigit(), r.text
            assert strict.client.post("/v1/cases", json=VERIFICATION).status_code == 201
    finally:
        strict.close()


def test_a_short_token_stops_the_api_without_printing_any_token(tmp_path):
    short, good = "tiny-token", "g" * 40
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TTBI_API_TOKENS": f"{good},{short}",
           "TTBI_DATABASE_URL": f"sqlite:///{tmp_path / 'db.sqlite3'}"}
    run = subprocess.run([sys.executable, "-m", "ttbi", "api", "--port", "1"], env=env, capture_output=True,
                         text=True, timeout=60, cwd=ROOT)
    assert run.returncode != 0
    out = run.stdout + run.stderr
    assert "shorter than 16 characters" in out and short not in out and good not in out, out[-2000:]


def test_a_block_past_its_soft_time_limit_fails_its_job_with_the_reason(own_database_url, tmp_path_factory):
    """TTBI_TASK_TIME_LIMIT 4 s: Celery's soft limit (3 s) interrupts a block of 16 speeds of 20 000 steps
    (each a few tenths of a second, well inside the 1 s before the hard limit)."""
    limited = Service(own_database_url, f"{SHARED_REDIS}/0", tmp_path_factory.mktemp("logs"),
                      TTBI_TASK_TIME_LIMIT="4", TTBI_VISIBILITY_TIMEOUT="30", TTBI_BLOCK_SIZE="16")
    slow = {**EX1_SLOW, "analysis": {**EX1_SLOW["analysis"], "time_steps": 20000}}
    try:
        limited.start_api()
        limited.start_worker("w1")
        job = limited.post_job({"case": slow, "speeds": SLOW_SPEEDS})
        done = limited.wait_job(job["id"], 120)
        assert done["status"] == "failed", done
        assert "exceeded the time limit of 4 s" in done["error"], done["error"]
        assert done["progress"]["done"] < 16
    finally:
        limited.close()
