"""Helpers of the service tests: real processes on this machine.

* ``redis_server`` — our own ``redis-server`` on a free port (no persistence), for tests that restart it;
  the other tests use the Redis on 127.0.0.1:6379 with a queue of their own (other engineers share it).
* ``database_url`` — a SQLite file in a temporary folder, or a fresh PostgreSQL database dropped afterwards.
* :class:`Service` — uvicorn (``app.cli.run_api``) and Celery workers (``celery -A worker.celery_app worker``)
  as subprocesses in their own process groups, configured only through ``TTBI_*`` variables, stopped at teardown.

Recovery settings are small (lease 3 s, reaper every 0.5 s) so that faults heal in seconds.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from contextlib import closing
from pathlib import Path

import httpx
from conftest import case_dict

import solver

ROOT = Path(__file__).resolve().parents[3]
PG_ADMIN = os.environ.get("TTBI_TEST_PG", "postgresql://postgres@127.0.0.1:5432/test")
SHARED_REDIS = os.environ.get("TTBI_TEST_REDIS", "redis://127.0.0.1:6379")

FAST_RECOVERY = {
    "TTBI_LEASE_SECONDS": "3", "TTBI_REAPER_INTERVAL": "0.5", "TTBI_RESEND_AFTER_SECONDS": "3",
    "TTBI_TASK_TIME_LIMIT": "60", "TTBI_VISIBILITY_TIMEOUT": "90", "TTBI_BLOCK_SIZE": "2",
}


def free_port() -> int:
    with closing(socket.socket()) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(predicate, timeout: float, what: str, interval: float = 0.1):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")


def stop_group(proc: subprocess.Popen, sig: int = signal.SIGTERM, timeout: float = 15) -> None:
    """Stop a process started with start_new_session=True, and everything it forked."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)
        except ProcessLookupError:
            pass
    try:  # children left behind by a SIGKILLed parent
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


# --- Redis ---------------------------------------------------------------------

class RedisServer:
    """A redis-server of our own, without persistence, that a test may kill and start again."""

    def __init__(self, workdir: Path):
        self.port, self.workdir, self.proc = free_port(), workdir, None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        self.proc = subprocess.Popen(["redis-server", "--port", str(self.port), "--bind", "127.0.0.1", "--save", "",
                                      "--appendonly", "no", "--dir", str(self.workdir)],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        wait_for(self.ping, 10, "redis-server")

    def ping(self) -> bool:
        try:
            with socket.create_connection(("127.0.0.1", self.port), timeout=0.5) as s:
                s.sendall(b"PING\r\n")
                return s.recv(16).startswith(b"+PONG")
        except OSError:
            return False

    def kill(self) -> None:
        stop_group(self.proc, signal.SIGKILL)

    def restart(self) -> None:
        self.kill()
        self.start()


# --- databases -------------------------------------------------------------------

def pg_admin(sql: str) -> None:
    import psycopg
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(sql)



# --- the service -------------------------------------------------------------------

_COMPILED: list[bool] = []


def compile_kernels() -> None:
    """Solve one short speed of a vehicle case and of a moving-force case in this process, once, so that numba
    writes its compiled kernels to its cache before any worker starts: on a clean clone a worker's first speed
    would otherwise spend seconds compiling, longer than the tests' short leases (FAST_RECOVERY)."""
    if _COMPILED:
        return
    for name in ("lou2007-ex1-full", "lou2007-verification"):
        d = case_dict(name)
        d["analysis"] = {**d["analysis"], "time_steps": 20, "speeds": {"start": 50.0, "stop": 50.0, "step": 1.0}}
        solver.run_sweep(solver.parse_case(d))
    _COMPILED.append(True)


class Service:
    """The API and any number of workers on one store and one queue."""

    def __init__(self, database_url: str, broker_url: str, logs: Path, **settings: str):
        self.env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT), **FAST_RECOVERY,
                    "TTBI_DATABASE_URL": database_url, "TTBI_BROKER_URL": broker_url,
                    "TTBI_QUEUE": f"ttbi-test-{uuid.uuid4().hex[:10]}", **settings}
        self.env.pop("TTBI_API_TOKENS", None) if "TTBI_API_TOKENS" not in settings else None
        self.logs, self.api, self.workers = logs, None, {}
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.client = httpx.Client(base_url=self.url, timeout=30)

    def _spawn(self, args: list[str], log_name: str) -> subprocess.Popen:
        log = open(self.logs / log_name, "ab")
        return subprocess.Popen(args, cwd=ROOT, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)

    def start_api(self) -> None:
        self.api = self._spawn([sys.executable, "-m", "ttbi", "api", "--host", "127.0.0.1", "--port", str(self.port)],
                               "api.log")

        def up():
            try:
                return self.client.get("/health").status_code in (200, 503)
            except httpx.TransportError:
                assert self.api.poll() is None, (self.logs / "api.log").read_text()
                return False
        wait_for(up, 30, "the API")

    def start_worker(self, name: str, concurrency: int = 1, ttbi_command: bool = False) -> subprocess.Popen:
        """``celery -A worker.celery_app worker`` (or ``ttbi worker``), ready to take tasks."""
        compile_kernels()
        log = self.logs / f"worker-{name}.log"
        offset = log.stat().st_size if log.exists() else 0
        args = ([sys.executable, "-m", "ttbi", "worker", "--concurrency", str(concurrency)] if ttbi_command else
                [sys.executable, "-m", "celery", "-A", "worker.celery_app", "worker", "-Q", self.env["TTBI_QUEUE"],
                 "-c", str(concurrency), "-n", f"{name}@%h", "--without-gossip", "--without-mingle", "--loglevel=INFO"])
        proc = self._spawn(args, log.name)
        self.workers[name] = proc

        def ready():
            assert proc.poll() is None, log.read_text()
            return b"ready." in log.read_bytes()[offset:]
        wait_for(ready, 60, f"worker {name}")
        return proc

    def stop_worker(self, name: str, sig: int = signal.SIGTERM) -> None:
        stop_group(self.workers.pop(name), sig)

    def close(self) -> None:
        for name in list(self.workers):
            self.stop_worker(name)
        if self.api is not None:
            stop_group(self.api)
        self.client.close()
        self.forget_queue()

    def forget_queue(self) -> None:
        """Delete this service's queue and kombu's bindings of it from the broker (others share it)."""
        import redis
        queue = self.env["TTBI_QUEUE"]
        try:
            with redis.Redis.from_url(self.env["TTBI_BROKER_URL"], socket_connect_timeout=2) as r:
                keys = [k for pattern in (f"{queue}*", f"_kombu.binding*.{queue}") for k in r.scan_iter(pattern)]
                if keys:
                    r.delete(*keys)
        except redis.ConnectionError:  # a test left its own Redis down
            pass

    # --- HTTP helpers ---
    def post_job(self, body: dict, headers: dict | None = None) -> dict:
        r = self.client.post("/v1/jobs", json=body, headers=headers)
        assert r.status_code == 202, r.text
        assert r.headers["location"] == f"/v1/jobs/{r.json()['id']}"
        return r.json()

    def job(self, job_id: str, headers: dict | None = None) -> dict:
        r = self.client.get(f"/v1/jobs/{job_id}", headers=headers)
        assert r.status_code == 200, r.text
        return r.json()

    def wait_job(self, job_id: str, timeout: float, statuses=("succeeded", "failed", "cancelled"),
                 headers: dict | None = None) -> dict:
        return wait_for(lambda: (j := self.job(job_id, headers))["status"] in statuses and j, timeout,
                        f"job {job_id} to reach {statuses}", interval=0.2)

    def results(self, job_id: str, headers: dict | None = None) -> dict:
        r = self.client.get(f"/v1/jobs/{job_id}/results", headers=headers)
        assert r.status_code == 200, r.text
        return r.json()


# --- the reference: the CLI's sweep ------------------------------------------------------

VERIFICATION = case_dict("lou2007-verification")
VERIFICATION_SPEEDS = {"start": 90.0, "stop": 97.0, "step": 1.0}  # 8 speeds around the first resonance
EX1 = case_dict("lou2007-ex1-full")
# Example 1 with three times the paper's time steps: ~0.15 s a speed here, slow enough to kill mid-job
EX1_SLOW = {**EX1, "name": "Example 1, 6000 steps", "analysis": {**EX1["analysis"], "time_steps": 6000}}
SLOW_SPEEDS = {"start": 60.0, "stop": 90.0, "step": 2.0}  # 16 speeds


_references: dict[str, dict] = {}


def reference(case: dict, speeds: dict) -> dict:
    """``solver.run_sweep`` (what ``ttbi sweep`` runs) for the same case and speeds, computed once."""
    key = json.dumps([case, speeds], sort_keys=True)
    if key not in _references:
        parsed = solver.parse_case(case)
        values = solver.case.SpeedRange(**speeds).values()
        _references[key] = json.loads(json.dumps(solver.run_sweep(parsed, speeds=values)))
    return _references[key]


def stored_speed_rows(database_url: str, job_id: str) -> list[tuple[int, float]]:
    """(speed index, speed) of every row the store holds for the job, read directly from the database."""
    from sqlalchemy import create_engine, text
    engine = create_engine(database_url)
    try:
        with engine.connect() as conn:
            return [tuple(r) for r in conn.execute(
                text("SELECT speed_index, speed FROM speed_results WHERE job_id = :j ORDER BY speed_index"),
                {"j": job_id})]
    finally:
        engine.dispose()


def block_rows(database_url: str, job_id: str) -> list[dict]:
    from sqlalchemy import create_engine, text
    engine = create_engine(database_url)
    try:
        with engine.connect() as conn:
            return [dict(r._mapping) for r in conn.execute(
                text('SELECT "index", state, owner, attempts, sends FROM blocks WHERE job_id = :j ORDER BY "index"'),
                {"j": job_id})]
    finally:
        engine.dispose()


#: How close "the same numbers" are: the solver's numba kernels give results that differ in the last digits
#: (~1e-13) between a process that compiled them and one that loaded them from numba's cache.
SAME_RTOL = 1e-9


def assert_same_results(actual, expected, where: str = "$") -> None:
    """The same document: same keys, lists and texts, numbers equal to ``SAME_RTOL``; names the first difference."""
    if isinstance(expected, dict):
        assert isinstance(actual, dict) and actual.keys() == expected.keys(), where
        for key in expected:
            assert_same_results(actual[key], expected[key], f"{where}.{key}")
    elif isinstance(expected, list):
        assert isinstance(actual, list) and len(actual) == len(expected), where
        for i, (a, e) in enumerate(zip(actual, expected)):
            assert_same_results(a, e, f"{where}[{i}]")
    elif isinstance(expected, float) and not isinstance(actual, bool):
        # a convergence check's change is a difference of two close peaks over one of them: equal to SAME_RTOL
        # in absolute terms (its relative error is the peaks' over the change)
        absolute = SAME_RTOL if where.rsplit(".", 1)[-1].startswith("change_") else 1e-18
        same = isinstance(actual, (int, float)) and math.isclose(actual, expected, rel_tol=SAME_RTOL, abs_tol=absolute)
        assert same, f"{where}: {actual!r} != {expected!r}"
    else:
        assert actual == expected, f"{where}: {actual!r} != {expected!r}"
