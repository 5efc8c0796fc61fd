"""``ttbi worker [--concurrency N]``: a Celery worker on the configured broker and queue."""

from __future__ import annotations

import os


def run_worker(concurrency: int | None = None, loglevel: str = "INFO") -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # prefork × BLAS threads would oversubscribe the cores
    # imported after that: the app imports the solver, and with it numpy and its BLAS
    from app.core.config import get_settings
    from worker.celery_app import celery_app

    settings = get_settings()
    argv = ["worker", f"--loglevel={loglevel}", f"--queues={settings.queue}",
            f"--concurrency={concurrency or settings.worker_concurrency}", "--without-gossip", "--without-mingle"]
    celery_app.worker_main(argv)
