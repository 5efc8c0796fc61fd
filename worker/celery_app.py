"""The worker's Celery app: configured from the service's one :class:`~app.core.config.Settings` by
:func:`app.core.queue.celery_config` (the configuration the API sends with), with the block task of
:mod:`worker.tasks`.

Run a worker with ``celery -A worker.celery_app worker`` (or ``ttbi worker``).
"""

from __future__ import annotations

import os

from celery import Celery, signals

from app.core import cache, db
from app.core.config import get_settings
from app.core.queue import celery_config
from worker.warmup import warm_up

celery_app = Celery("ttbi", include=["worker.tasks"])
celery_app.conf.update(celery_config(get_settings()))
app = celery_app  # ``celery -A worker.celery_app`` finds it under either name


@signals.worker_init.connect
def _create_schema(**_) -> None:
    """Create the tables, then close every connection: the main process forks pool children at any time
    (a child that died is replaced), and SQLite's state must never cross a fork.  The main process holds
    no database connection; the reaper runs in the API (:mod:`app.service.reaper`).  Then load the solver's
    kernels (:func:`worker.warmup.warm_up`), which every child inherits."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    db.create_schema(get_settings())
    db.close_engines()
    warm_up()  # the solver's kernels loaded here, before the pool forks: no child loads them on its first block


@signals.worker_process_init.connect
def _after_fork(**_) -> None:
    """A new pool child: forget any engine and cached model inherited from the main process, open and build
    its own on first use."""
    db.forget_engine()
    cache.forget()
