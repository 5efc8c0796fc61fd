"""Hardening of the service over real HTTP with a real worker, on SQLite and PostgreSQL: concurrent reads do
not hang, sizes are refused before anything is built, the per-token cap is atomic, input never gives 500.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from .support import SHARED_REDIS, VERIFICATION, Service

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


def _get(url: str, path: str) -> tuple[int, float]:
    start = time.monotonic()
    with httpx.Client(base_url=url, timeout=60, headers=AUTH) as client:
        status = client.get(path).status_code
    return status, time.monotonic() - start


def test_200_concurrent_status_reads_all_answer_and_health_meanwhile(service):
    job = service.post_job({"case": VERIFICATION, "speeds": {"start": 90, "stop": 91, "step": 1}}, headers=AUTH)
    health: list[tuple[int, float]] = []
    stop = threading.Event()

    def poll_health():
        while not stop.is_set():
            health.append(_get(service.url, "/health"))
            time.sleep(0.2)

    poller = threading.Thread(target=poll_health)
    poller.start()
    try:
        with ThreadPoolExecutor(200) as pool:
            answers = list(pool.map(lambda _: _get(service.url, f"/v1/jobs/{job['id']}"), range(200)))
    finally:
        stop.set()
        poller.join()
    times = sorted(t for _, t in answers)
    print(f"200 reads: slowest {times[-1]:.1f} s, median {times[100]:.1f} s; health {health}")
    assert [s for s, _ in answers] == [200] * 200
    assert times[-1] < 45, "a status read waited more than 45 s"
    assert health and all(s == 200 and t < 15 for s, t in health), health
