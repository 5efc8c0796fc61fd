"""Faults that really happen: a pool child SIGKILLed, the whole worker SIGKILLed, Redis restarted, the broker
down when a job is posted, a block that keeps killing its worker.

Our own redis-server (``redis_server``), so that restarting it disturbs nobody.  The faults are the worker's and
the broker's, and recovery is the same SQL on either store: every test runs on SQLite, and the whole-worker kill
(lease expiry, the reaper, a new worker) on PostgreSQL too (the PostgreSQL connection drops are
test_hardening.py's).  Each test
ends with the job finished within a stated time, every speed stored exactly once, and the numbers equal to
the CLI's sweep.  Example 1 with 6000 time steps (~0.15 s per speed) in blocks of two speeds is slow enough to kill
mid-run.
"""

from __future__ import annotations

import os
import signal
import time

import pytest

from .support import (
    EX1_SLOW,
    SLOW_SPEEDS,
    Service,
    assert_same_results,
    block_rows,
    reference,
    stored_speed_rows,
    wait_for,
)

N_SPEEDS = 16
RECOVERY_S = 90  # bound on a job's end after the fault: lease 3 s + reaper 0.5 s + the rerun, on a busy machine


#: The tests that run on PostgreSQL as well as on SQLite.
ON_POSTGRESQL = {"test_whole_worker_killed_then_a_new_worker"}


@pytest.fixture
def store_url(database_url, request):
    """The module runs once on SQLite and once on PostgreSQL (see conftest.database_url); on PostgreSQL only
    the tests of :data:`ON_POSTGRESQL`."""
    if database_url.startswith("postgresql") and request.node.originalname not in ON_POSTGRESQL:
        pytest.skip("a worker or broker fault: run on SQLite (the store's recovery SQL is the same)")
    return database_url


@pytest.fixture
def service(store_url, redis_server, tmp_path):
    svc = Service(store_url, redis_server.url, tmp_path)
    yield svc
    svc.close()
    if not redis_server.ping():
        redis_server.start()


def running_block(store_url: str, job_id: str) -> dict:
    return next((b for b in block_rows(store_url, job_id) if b["state"] == "running" and b["owner"]), None)


def assert_complete_and_correct(svc: Service, store_url: str, job_id: str) -> None:
    job = svc.wait_job(job_id, RECOVERY_S)
    assert job["status"] == "succeeded", job
    rows = stored_speed_rows(store_url, job_id)
    assert [i for i, _ in rows] == list(range(N_SPEEDS))  # each speed once
    assert_same_results(svc.results(job_id), reference(EX1_SLOW, SLOW_SPEEDS))


def start_mid_job(svc: Service, store_url: str) -> dict:
    job = svc.post_job({"case": EX1_SLOW, "speeds": SLOW_SPEEDS})
    wait_for(lambda: len(stored_speed_rows(store_url, job["id"])) >= 3, 60, "three speeds stored")
    return job


def test_pool_child_killed_mid_block(service, store_url):
    service.start_api()
    worker = service.start_worker("w1")
    job = start_mid_job(service, store_url)
    block = wait_for(lambda: running_block(store_url, job["id"]), 30, "a running block")
    child = int(block["owner"].rsplit(":", 1)[1])
    assert child != worker.pid
    os.kill(child, signal.SIGKILL)
    assert_complete_and_correct(service, store_url, job["id"])
    again = next(b for b in block_rows(store_url, job["id"]) if b["index"] == block["index"])
    assert again["attempts"] == 2 and again["state"] == "done"


def test_whole_worker_killed_then_a_new_worker(service, store_url):
    service.start_api()
    service.start_worker("w1")
    job = start_mid_job(service, store_url)
    service.stop_worker("w1", signal.SIGKILL)  # main process and pool child at once: nothing is acknowledged
    stopped = len(stored_speed_rows(store_url, job["id"]))
    assert stopped < N_SPEEDS
    time.sleep(1.0)
    assert len(stored_speed_rows(store_url, job["id"])) == stopped  # really dead
    started = time.monotonic()
    service.start_worker("w2", ttbi_command=True)
    assert_complete_and_correct(service, store_url, job["id"])
    assert time.monotonic() - started < RECOVERY_S


def test_redis_restarted_mid_job(service, store_url, redis_server):
    service.start_api()
    service.start_worker("w1")
    job = start_mid_job(service, store_url)
    redis_server.restart()  # no persistence: the queued and unacknowledged messages are gone
    assert_complete_and_correct(service, store_url, job["id"])


def test_broker_down_when_posting(service, store_url, redis_server):
    service.start_api()
    service.start_worker("w1")
    redis_server.kill()
    started = time.monotonic()
    job = service.post_job({"case": EX1_SLOW, "speeds": SLOW_SPEEDS})
    assert job["status"] == "queued" and time.monotonic() - started < 10
    assert all(b["state"] == "pending" for b in block_rows(store_url, job["id"]))
    assert service.client.get("/health").json()["broker"]["ok"] is False
    redis_server.start()
    assert_complete_and_correct(service, store_url, job["id"])


def test_block_that_keeps_killing_its_worker_fails_the_job(store_url, redis_server, tmp_path):
    svc = Service(store_url, redis_server.url, tmp_path, TTBI_MAX_ATTEMPTS="2", TTBI_BLOCK_SIZE="8")
    try:
        svc.start_api()
        svc.start_worker("w1")
        job = svc.post_job({"case": EX1_SLOW, "speeds": {"start": 60.0, "stop": 74.0, "step": 2.0}})  # one block
        for attempt in (1, 2):
            block = wait_for(lambda n=attempt: (b := running_block(store_url, job["id"])) and b["attempts"] == n and b,
                             30, f"attempt {attempt}", interval=0.02)
            os.kill(int(block["owner"].rsplit(":", 1)[1]), signal.SIGKILL)
        failed = svc.wait_job(job["id"], RECOVERY_S)
        assert failed["status"] == "failed"
        assert "block 0 (speeds 60 to 74 m/s) was started 2 times without finishing" in failed["error"]
        time.sleep(1.0)
        assert svc.job(job["id"])["status"] == "failed"  # final
    finally:
        svc.close()
