"""Service benchmark: a sweep through the service against the CLI's sweep, a 1-speed job's latency, results GET/s.

Run:  python bench/bench_service.py [--case ex1|hslm] [--workers 1 2] [--repeat 3] [--baseline DIR]
                                    [--requests 2000] [--seconds 20] [--no-write]

For each worker count N and source tree (this one and, with ``--baseline DIR``, another checkout of the
project, e.g. ``git archive main | tar -x -C DIR``, the two interleaved round by round so that both see the
same load of a shared machine), ``--repeat`` rounds of:
* through the service: ``ttbi api`` (one per tree) and a fresh ``ttbi worker --concurrency N`` on a SQLite
  store and a redis-server of our own (loopback); POST the case (``ex1``: examples/cases/lou2007-ex1-full.json,
  96 speeds; ``hslm``: bench/cases/hslm-a-20m-envelope.json, ten trains × 57 speeds on the modal path) and
  take the job's stored ``finished_at - created_at``: the first job after the worker started is *cold* (its
  pool processes load the compiled kernels and build the model), the second *warm*; then a 1-speed job on
  the warm worker, timed from the client (POST sent → ``succeeded`` read, polling every 5 ms) and as stored;
* the CLI: ``solver.run_sweep(case, workers=N)`` timed inside a fresh process (what ``ttbi sweep
  --workers N`` runs: model, static reference, all speeds on N threads), and the whole ``ttbi sweep``
  process from the shell's point of view.
Figures are medians over the rounds; overhead = service / CLI ``run_sweep`` - 1.
Then ``GET /v1/jobs/{id}/results`` of a finished job (this tree) from parallel loopback clients, bounded
in count and time: requests per second and latency percentiles.

Figures go to bench/results/bench_service.json (``hslm``: bench_service_hslm.json) and the "Service" section
of docs/performance.md (``hslm``: "Service: the HSLM envelope").  The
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
import statistics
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
CASES = {"ex1": ROOT / "examples" / "cases" / "lou2007-ex1-full.json",
         "hslm": ROOT / "bench" / "cases" / "hslm-a-20m-envelope.json"}
#: Results file and section of docs/performance.md per case.
RESULTS = {"ex1": ROOT / "bench" / "results" / "bench_service.json",
           "hslm": ROOT / "bench" / "results" / "bench_service_hslm.json"}
SECTION = {"ex1": "## Service", "hslm": "## Service: the HSLM envelope"}
PERFORMANCE = ROOT / "docs" / "performance.md"


def free_port() -> int:
    with closing(socket.socket()) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait(predicate, timeout: float, what: str, every: float = 0.1):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if value := predicate():
                return value
        except httpx.TransportError:
            pass
        time.sleep(every)
    raise SystemExit(f"timed out waiting for {what}")


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def spawn(args: list[str], env: dict, log: Path, cwd: Path = ROOT) -> subprocess.Popen:
    return subprocess.Popen(args, cwd=cwd, env=env, stdout=open(log, "ab"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def seconds(a: str, b: str) -> float:
    return (datetime.fromisoformat(b) - datetime.fromisoformat(a)).total_seconds()


class Service:
    """``ttbi api`` of a source tree on its own SQLite store and queue; workers started and stopped by round."""

    def __init__(self, tree: Path, name: str, tmp: Path, redis_url: str):
        self.tree, self.tmp, self.name = tree, tmp, name
        self.env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(tree),
                    "TTBI_DATABASE_URL": f"sqlite:///{tmp / f'bench-{name}.sqlite3'}",
                    "TTBI_BROKER_URL": redis_url, "TTBI_QUEUE": f"bench-{os.getpid()}-{name}"}
        port = free_port()
        self.url = f"http://127.0.0.1:{port}"
        self.api = spawn([sys.executable, "-m", "ttbi", "api", "--port", str(port)], self.env, tmp / f"api-{name}.log",
                         tree)
        self.client = httpx.Client(base_url=self.url, timeout=60)
        self.worker: subprocess.Popen | None = None
        wait(lambda: self.client.get("/health").status_code == 200, 60, "the API and the broker")

    def start_worker(self, workers: int) -> None:
        log = self.tmp / f"worker-{self.name}-{workers}-{time.monotonic_ns()}.log"
        self.worker = spawn([sys.executable, "-m", "ttbi", "worker", "--concurrency", str(workers)], self.env, log,
                            self.tree)
        wait(lambda: b"ready." in log.read_bytes(), 60, "the worker")

    def job(self, body: dict, every: float = 0.1) -> tuple[dict, float]:
        """Run a job to its end: (the job, seconds from sending the POST to reading ``succeeded``)."""
        t = time.perf_counter()
        job_id = self.client.post("/v1/jobs", json=body).json()["id"]
        job = wait(lambda: (j := self.client.get(f"/v1/jobs/{job_id}").json())["status"] in
                   ("succeeded", "failed", "cancelled") and j, 900, "the sweep", every)
        assert job["status"] == "succeeded", job
        return job, time.perf_counter() - t

    def round(self, case: dict, workers: int) -> dict:
        """A fresh worker: a cold job, a warm job, a 1-speed job (stored seconds; the last also from the client)."""
        self.start_worker(workers)
        try:
            cold, _ = self.job({"case": case})
            warm, _ = self.job({"case": case})
            speed = case["analysis"]["speeds"]["start"]
            one, client_s = self.job({"case": case, "speeds": {"start": speed, "stop": speed, "step": 1.0}}, 0.005)
        finally:
            stop(self.worker)
        self.last_job = warm["id"]
        return {"cold_s": stored_seconds(cold), "warm_s": stored_seconds(warm), "one_speed_s": stored_seconds(one),
                "one_speed_client_s": client_s}

    def close(self) -> None:
        self.client.close()
        stop(self.api)


def stored_seconds(job: dict) -> float:
    return seconds(job["created_at"], job["finished_at"])


def cli_sweep(tree: Path, case: Path, workers: int, tmp: Path) -> tuple[float, float]:
    """(run_sweep inside its process, the whole ``ttbi sweep`` process) wall seconds, from source tree ``tree``."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(tree)}
    code = (f"import time, solver; c = solver.load_case({str(case)!r}); t = time.perf_counter(); "
            f"solver.run_sweep(c, workers={workers}); print(time.perf_counter() - t)")
    inner = float(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                                 cwd=tree, env=env).stdout.split()[-1])
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ttbi", "sweep", str(case), "--out", str(tmp / f"cli-{workers}"),
                    "--workers", str(workers)], check=True, capture_output=True, cwd=tree, env=env)
    return inner, time.perf_counter() - t


def figures(rounds: list[dict], cli: list[tuple[float, float]], workers: int) -> dict:
    """Medians over the rounds, and the overheads over the CLI's ``run_sweep``."""
    med = {k: statistics.median(r[k] for r in rounds) for k in rounds[0]}
    inner = statistics.median(c[0] for c in cli)
    return {"workers": workers, **{k: round(v, 4) for k, v in med.items()}, "cli_run_sweep_s": round(inner, 4),
            "cli_process_s": round(statistics.median(c[1] for c in cli), 4),
            "overhead_cold": med["cold_s"] / inner - 1, "overhead_warm": med["warm_s"] / inner - 1,
            "samples": rounds, "cli_samples": cli}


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
    lines = [SECTION[report["case"]], "",
             f"`python bench/bench_service.py --case {report['case']}` on {report['machine']}, {report['date']}, load "
             f"average {report['load_average']:.1f} before the run (a shared machine: compare the figures of one run "
             f"with each other). {report['case_text']}; blocks of 8 speeds, SQLite store, Redis on loopback; "
             f"medians of {report['repeat']} rounds, each with a fresh worker.", "",
             "| tree | worker processes | service, cold [s] | service, warm [s] | CLI `run_sweep` [s] "
             "| whole `ttbi sweep` [s] | overhead cold | overhead warm | 1-speed job, stored [s] "
             "| 1-speed job, client [s] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in report["sweeps"]:
        lines.append(f"| {row['tree']} | {row['workers']} | {row['cold_s']:.2f} | {row['warm_s']:.2f} | "
                     f"{row['cli_run_sweep_s']:.2f} | {row['cli_process_s']:.2f} | {row['overhead_cold']:+.0%} | "
                     f"{row['overhead_warm']:+.0%} | {row['one_speed_s']:.3f} | {row['one_speed_client_s']:.3f} |")
    lines += ["", "Service time is the job's stored `finished_at − created_at`; cold is the first job after "
              "the worker started (its pool processes build the model; the worker loads the solver's kernels before it "
              "forks them, worker/warmup.py, where a baseline without that loads them in its cold job), warm the "
              "second; overhead = service / CLI `run_sweep` − 1. The CLI time is "
              "`solver.run_sweep(case, workers=N)` inside its process (model, static reference, all speeds on "
              "N threads); the whole `ttbi sweep` adds the interpreter, imports and writing the files. The "
              "1-speed job (the case's first speed) runs on the warm worker; *client* is from sending the POST "
              "(which sizes the job and computes its summary in the API) to reading `succeeded`, polling every 5 ms.",
              ""]
    if r := report.get("results_get"):
        lines += [f"`GET /v1/jobs/{{id}}/results` of the finished job (a {report['document_bytes'] // 1024} KiB "
                  f"document), {r['clients']} loopback clients, {r['requests']} requests: **{r['per_second']:.0f} "
                  f"requests/s**, p50 {r['p50_ms']} ms, p99 {r['p99_ms']} ms (one uvicorn process).", ""]
    return "\n".join(lines)


def write_performance(section: str, heading: str) -> None:
    """Put the section under ``heading`` into docs/performance.md, leaving every other section as it is."""
    text = PERFORMANCE.read_text() if PERFORMANCE.exists() else "# Performance\n\n"
    pattern = re.compile(rf"^{re.escape(heading)}\n.*?(?=^## |\Z)", re.S | re.M)
    text = pattern.sub(section + "\n", text) if pattern.search(text) else text.rstrip("\n") + "\n\n" + section + "\n"
    PERFORMANCE.write_text(text)


CASE_TEXT = {"ex1": "Example 1, `lou2007-ex1-full.json`: 96 speeds × 2000 steps, 332 DOF (Woodbury path)",
             "hslm": "The HSLM-A1…A10 envelope, `bench/cases/hslm-a-20m-envelope.json`: 10 trains × 57 speeds "
                     "(modal path, about 1 ms a speed)"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=CASES, default="ex1")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeat", type=int, default=3, help="rounds per tree and worker count (default 3)")
    parser.add_argument("--baseline", type=Path, help="another source tree of the project, run interleaved")
    parser.add_argument("--requests", type=int, default=2000)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()
    trees = {"this": ROOT, **({"baseline": args.baseline.resolve()} if args.baseline else {})}
    case_path = CASES[args.case]
    case = json.loads(case_path.read_text())
    report = {"machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
              "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "load_average": os.getloadavg()[0],
              "case": args.case, "case_text": CASE_TEXT[args.case], "repeat": args.repeat,
              "baseline": str(args.baseline) if args.baseline else None, "sweeps": []}

    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        redis_port = free_port()
        redis = subprocess.Popen(["redis-server", "--port", str(redis_port), "--bind", "127.0.0.1", "--save", "",
                                  "--appendonly", "no"], stdout=subprocess.DEVNULL, start_new_session=True)
        services: dict[str, Service] = {}
        try:
            for name, tree in trees.items():
                services[name] = Service(tree, name, tmp, f"redis://127.0.0.1:{redis_port}/0")
                cli_sweep(tree, case_path, 1, tmp)  # untimed: a fresh tree compiles its kernels once
            for workers in args.workers:
                rounds: dict[str, list[dict]] = {name: [] for name in trees}
                cli: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
                for _ in range(args.repeat):
                    for name, tree in trees.items():
                        rounds[name].append(services[name].round(case, workers))
                        cli[name].append(cli_sweep(tree, case_path, workers, tmp))
                for name in trees:
                    row = {"tree": name, **figures(rounds[name], cli[name], workers)}
                    report["sweeps"].append(row)
                    print(json.dumps({k: v for k, v in row.items() if "samples" not in k}), flush=True)
            this = services["this"]
            report["document_bytes"] = len(this.client.get(f"/v1/jobs/{this.last_job}/results").content)
            report["results_get"] = load(this.url, this.last_job, args.requests, args.seconds)
            print(json.dumps(report["results_get"]), flush=True)
        finally:
            for service in services.values():
                service.close()
            stop(redis)
    if not args.no_write:
        RESULTS[args.case].write_text(json.dumps(report, indent=2) + "\n")
        write_performance(markdown(report), SECTION[args.case])
    print(markdown(report))


if __name__ == "__main__":
    main()
