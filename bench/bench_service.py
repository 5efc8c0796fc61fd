"""Service benchmark: the Example 1 sweep through the service against the CLI's sweep, and results GET/s.

Run:  python bench/bench_service.py [--workers 1 2] [--requests 2000] [--seconds 20] [--no-write]

For each worker count N, in the same run on this machine:
* through the service: ``ttbi api`` and ``ttbi worker --concurrency N`` on a SQLite store and a
  redis-server of our own (loopback), POST examples/cases/lou2007-ex1-full.json (96 speeds), and take the
  job's stored ``finished_at - created_at``; the job is run twice (cold pool processes, then warm);
* the CLI: ``solver.run_sweep(case, workers=N)`` timed inside a fresh process (what ``ttbi sweep
  --workers N`` runs, with its process pool, model and static reference), and the whole ``ttbi sweep``
  process from the shell's point of view;
* overhead = service / CLI - 1.
Then ``GET /v1/jobs/{id}/results`` of the finished job from parallel loopback clients, bounded in count and
time: requests per second and latency percentiles.

Figures go to bench/results/bench_service.json and the "Service" section of docs/performance.md.  The
machine is shared: compare figures of one run with each other.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import closing
from datetime import datetime
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "examples" / "cases" / "lou2007-ex1-full.json"
RESULTS = ROOT / "bench" / "results" / "bench_service.json"
PERFORMANCE = ROOT / "docs" / "performance.md"


def free_port() -> int:
    with closing(socket.socket()) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait(predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if value := predicate():
                return value
        except httpx.TransportError:
            pass
        time.sleep(0.1)
    raise SystemExit(f"timed out waiting for {what}")


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def spawn(args: list[str], env: dict, log: Path) -> subprocess.Popen:
    return subprocess.Popen(args, cwd=ROOT, env=env, stdout=open(log, "ab"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def seconds(a: str, b: str) -> float:
    return (datetime.fromisoformat(b) - datetime.fromisoformat(a)).total_seconds()


def service_sweeps(workers: int, tmp: Path, redis_url: str, runs: int = 2) -> tuple[list[float], str, str, tuple]:
    """Stored finished_at - created_at of ``runs`` Example 1 jobs: (times, API url, last job id, what runs)."""
    port = free_port()
    env = {**os.environ, "OMP_NUM_THREADS": "1", "TTBI_DATABASE_URL": f"sqlite:///{tmp / f'bench-{workers}.sqlite3'}",
           "TTBI_BROKER_URL": redis_url, "TTBI_QUEUE": f"bench-{os.getpid()}-{workers}"}
    api = spawn([sys.executable, "-m", "ttbi", "api", "--port", str(port)], env, tmp / "api.log")
    worker = spawn([sys.executable, "-m", "ttbi", "worker", "--concurrency", str(workers)], env, tmp / "worker.log")
    url = f"http://127.0.0.1:{port}"
    client = httpx.Client(base_url=url, timeout=60)
    try:
        wait(lambda: client.get("/health").status_code == 200, 60, "the API and the broker")
        wait(lambda: b"ready." in (tmp / "worker.log").read_bytes(), 60, "the worker")
        case = json.loads(CASE.read_text())
        times, job_id = [], None
        for _ in range(runs):
            job_id = client.post("/v1/jobs", json={"case": case}).json()["id"]
            job = wait(lambda job_id=job_id: (j := client.get(f"/v1/jobs/{job_id}").json())["status"] in
                       ("succeeded", "failed", "cancelled") and j, 900, "the sweep")
            assert job["status"] == "succeeded", job
            times.append(seconds(job["created_at"], job["finished_at"]))
        return times, url, job_id, (api, worker, client)
    except BaseException:
        for proc in (worker, api):
            stop(proc)
        raise


def cli_sweep(workers: int, tmp: Path) -> tuple[float, float]:
    """(run_sweep inside its process, the whole ``ttbi sweep`` process) wall seconds."""
    code = (f"import time, solver; c = solver.load_case({str(CASE)!r}); t = time.perf_counter(); "
            f"solver.run_sweep(c, workers={workers}); print(time.perf_counter() - t)")
    inner = float(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                                 env={**os.environ, "OMP_NUM_THREADS": "1"}).stdout.split()[-1])
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ttbi", "sweep", str(CASE), "--out", str(tmp / f"cli-{workers}"),
                    "--workers", str(workers)], check=True, capture_output=True,
                   env={**os.environ, "OMP_NUM_THREADS": "1"})
    return inner, time.perf_counter() - t


def load(url: str, job_id: str, requests: int, seconds_max: float, clients: int = 8) -> dict:
    """GET the results document from ``clients`` threads, ``requests`` in all or for ``seconds_max``."""
    latencies: list[float] = []
    lock, stop_at = threading.Lock(), time.monotonic() + seconds_max
    counter = iter(range(requests))

    def run():
        with httpx.Client(base_url=url, timeout=30) as client:
            while time.monotonic() < stop_at:
                with lock:
                    if next(counter, None) is None:
                        return
                t = time.perf_counter()
                r = client.get(f"/v1/jobs/{job_id}/results")
                assert r.status_code == 200
                with lock:
                    latencies.append(time.perf_counter() - t)

    started = time.perf_counter()
    threads = [threading.Thread(target=run) for _ in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    elapsed = time.perf_counter() - started
    latencies.sort()
    return {"requests": len(latencies), "clients": clients, "seconds": round(elapsed, 2),
            "per_second": round(len(latencies) / elapsed, 1),
            "p50_ms": round(1000 * latencies[len(latencies) // 2], 1),
            "p99_ms": round(1000 * latencies[int(len(latencies) * 0.99)], 1)}


def markdown(report: dict) -> str:
    lines = ["## Service", "",
             f"`python bench/bench_service.py` on {report['machine']}, {report['date']} (a shared machine: "
             "compare the figures of one run with each other). Example 1, `lou2007-ex1-full.json`: 96 speeds × "
             "2000 steps, 332 DOF, blocks of 8 speeds, SQLite store, Redis on loopback.", "",
             "| worker processes | service, cold [s] | service, warm [s] | CLI `run_sweep` [s] "
             "| whole `ttbi sweep` [s] "
             "| overhead cold | overhead warm |",
             "|---|---|---|---|---|---|---|"]
    for row in report["sweeps"]:
        lines.append(f"| {row['workers']} | {row['service_s'][0]:.2f} | {row['service_s'][-1]:.2f} | "
                     f"{row['cli_run_sweep_s']:.2f} | {row['cli_process_s']:.2f} | {row['overhead_cold']:+.0%} | "
                     f"{row['overhead_warm']:+.0%} |")
    r = report["results_get"]
    lines += ["", "Service time is the job's stored `finished_at − created_at`; cold is the first job after "
              "the worker started (each pool process loads the compiled kernels and builds the model once), "
              "warm the second; overhead = service / CLI `run_sweep` − 1. The CLI time is "
              "`solver.run_sweep(case, workers=N)` inside its process "
              "(process pool, model, static reference, all speeds); the whole `ttbi sweep` adds the "
              "interpreter, imports and writing the files.", "",
              f"`GET /v1/jobs/{{id}}/results` of the finished job (a {report['document_bytes'] // 1024} KiB "
              f"document), {r['clients']} loopback clients, {r['requests']} requests: **{r['per_second']:.0f} "
              f"requests/s**, p50 {r['p50_ms']} ms, p99 {r['p99_ms']} ms (one uvicorn process).", ""]
    return "\n".join(lines)


def write_performance(section: str) -> None:
    """Put the Service section into docs/performance.md, leaving every other section as it is."""
    text = PERFORMANCE.read_text() if PERFORMANCE.exists() else "# Performance\n\n"
    pattern = re.compile(r"^## Service\n.*?(?=^## |\Z)", re.S | re.M)
    text = pattern.sub(section + "\n", text) if pattern.search(text) else text.rstrip("\n") + "\n\n" + section + "\n"
    PERFORMANCE.write_text(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--requests", type=int, default=2000)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        redis_port = free_port()
        redis = subprocess.Popen(["redis-server", "--port", str(redis_port), "--bind", "127.0.0.1", "--save", "",
                                  "--appendonly", "no"], stdout=subprocess.DEVNULL, start_new_session=True)
        report = {"machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
                  "date": time.strftime("%Y-%m-%d"), "sweeps": []}
        try:
            for workers in args.workers:
                times, url, job_id, running = service_sweeps(workers, tmp, f"redis://127.0.0.1:{redis_port}/0")
                api, worker, client = running
                try:
                    stop(worker)  # idle, but out of the way of the CLI run
                    inner, whole = cli_sweep(workers, tmp)
                    row = {"workers": workers, "service_s": times, "cli_run_sweep_s": inner, "cli_process_s": whole,
                           "overhead_warm": times[-1] / inner - 1, "overhead_cold": times[0] / inner - 1}
                    report["sweeps"].append(row)
                    print(json.dumps(row), flush=True)
                    if workers == args.workers[-1]:
                        report["document_bytes"] = len(client.get(f"/v1/jobs/{job_id}/results").content)
                        report["results_get"] = load(url, job_id, args.requests, args.seconds)
                        print(json.dumps(report["results_get"]), flush=True)
                finally:
                    client.close()
                    stop(worker)
                    stop(api)
        finally:
            stop(redis)
    if not args.no_write:
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        RESULTS.write_text(json.dumps(report, indent=2) + "\n")
        write_performance(markdown(report))
    print(markdown(report))


if __name__ == "__main__":
    main()
