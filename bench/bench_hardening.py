"""Service hardening figures: 200 concurrent status reads, and the API's memory under a fine-mesh POST.

Run:  python bench/bench_hardening.py [--clients 200] [--rounds 3] [--no-write]

One ``ttbi api`` (uvicorn) on a SQLite store and the Redis on 127.0.0.1:6379 (a queue of its own), no worker
(a queued job is read):

* ``--clients`` threads each send one ``GET /v1/jobs/{id}`` at the same moment, ``--rounds`` times: requests
  per second over a round (clients / wall time of the round), latency p50 and p99 over all rounds, the
  status codes, and the slowest ``/health`` answered meanwhile;
* the verification case with ``mesh.element_length`` 0.032 m (2032 DOF; the static reference alone would
  need ~2 GB): the API's answer, how long it took and the API process's peak resident memory (VmHWM)
  before and after.

Figures go to bench/results/bench_hardening.json and the "Service hardening" section of docs/performance.md.
The machine is shared: compare figures of one run with each other.
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
from tests.app.service.support import SHARED_REDIS, VERIFICATION, Service  # noqa: E402

RESULTS = ROOT / "bench" / "results" / "bench_hardening.json"
PERFORMANCE = ROOT / "docs" / "performance.md"
FINE_MESH = {**VERIFICATION, "name": "fine mesh", "mesh": {"element_length": 0.032}}
ONE_SPEED = {"start": 90, "stop": 90, "step": 1}


def peak_rss_mb(pid: int) -> float:
    line = next(x for x in open(f"/proc/{pid}/status") if x.startswith("VmHWM:"))
    return int(line.split()[1]) / 1024


def timed_get(client: httpx.Client, path: str) -> tuple[int, float]:
    start = time.monotonic()
    try:
        status = client.get(path).status_code
    except httpx.TransportError:
        status = 0
    return status, time.monotonic() - start


def concurrent_reads(service: Service, job_id: str, clients: int, rounds: int) -> dict:
    latencies, codes, rates, health = [], {}, [], []
    # one client, a connection per thread: the clients' own setup stays out of the figures
    client = httpx.Client(base_url=service.url, timeout=90, limits=httpx.Limits(max_connections=clients + 1))
    for _ in range(rounds):
        stop = threading.Event()

        def poll(stop: threading.Event = stop) -> None:
            while not stop.is_set():
                health.append(timed_get(client, "/health")[1])
                time.sleep(0.2)

        poller = threading.Thread(target=poll)
        poller.start()
        start = time.monotonic()
        with ThreadPoolExecutor(clients) as pool:
            answers = list(pool.map(lambda _: timed_get(client, f"/v1/jobs/{job_id}"), range(clients)))
        rates.append(clients / (time.monotonic() - start))
        stop.set()
        poller.join()
        for status, seconds in answers:
            codes[str(status)] = codes.get(str(status), 0) + 1
            latencies.append(seconds)
    client.close()
    latencies.sort()
    return {"clients": clients, "rounds": rounds, "codes": codes, "per_second": sorted(rates)[len(rates) // 2],
            "p50_ms": round(1000 * latencies[len(latencies) // 2]),
            "p99_ms": round(1000 * latencies[int(0.99 * (len(latencies) - 1))]),
            "health_max_ms": round(1000 * max(health)) if health else None}


def fine_mesh_post(service: Service) -> dict:
    before = peak_rss_mb(service.api.pid)
    start = time.monotonic()
    r = service.client.post("/v1/jobs", json={"case": FINE_MESH, "speeds": ONE_SPEED})
    seconds = time.monotonic() - start
    return {"status": r.status_code, "seconds": round(seconds, 3), "path": r.json()["errors"][0]["path"],
            "peak_rss_before_mb": round(before), "peak_rss_after_mb": round(peak_rss_mb(service.api.pid))}


def markdown(report: dict) -> str:
    g, f = report["reads"], report["fine_mesh"]
    return "\n".join([
        "## Service hardening", "",
        f"`python bench/bench_hardening.py` on {report['machine']}, {report['date']} (a shared machine). One "
        "uvicorn process, SQLite store, no worker.", "",
        f"* {g['clients']} simultaneous `GET /v1/jobs/{{id}}`, {g['rounds']} rounds: status codes {g['codes']}, "
        f"**{g['per_second']:.0f} requests/s** (median round), p50 {g['p50_ms']} ms, **p99 {g['p99_ms']} ms**; "
        f"`/health` meanwhile answered within {g['health_max_ms']} ms.",
        f"* `POST /v1/jobs` of the verification case with `element_length` 0.032 m: {f['status']} naming "
        f"`{f['path']}` in {f['seconds']} s; **API peak memory {f['peak_rss_before_mb']} MB before, "
        f"{f['peak_rss_after_mb']} MB after** (before the size limits were checked from the case alone, the "
        "API built the model and its static reference: 1.9 GB).", ""])


def write_performance(section: str) -> None:
    text = PERFORMANCE.read_text()
    pattern = re.compile(r"^## Service hardening\n.*?(?=^## |\Z)", re.S | re.M)
    text = pattern.sub(section + "\n", text) if pattern.search(text) else text.rstrip("\n") + "\n\n" + section + "\n"
    PERFORMANCE.write_text(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        service = Service(f"sqlite:///{tmp}/ttbi.sqlite3", f"{SHARED_REDIS}/0", Path(tmp))
        try:
            try:
                service.start_api()
            except AssertionError:
                sys.exit((Path(tmp) / "api.log").read_text()[-3000:])
            job = service.post_job({"case": VERIFICATION, "speeds": ONE_SPEED})
            report = {"machine": f"{platform.machine()}, {platform.python_version()}",
                      "date": datetime.now().strftime("%Y-%m-%d"),
                      "reads": concurrent_reads(service, job["id"], args.clients, args.rounds),
                      "fine_mesh": fine_mesh_post(service)}
        finally:
            service.close()
    print(json.dumps(report, indent=2))
    if not args.no_write:
        RESULTS.write_text(json.dumps(report, indent=2) + "\n")
        write_performance(markdown(report))


if __name__ == "__main__":
    main()
