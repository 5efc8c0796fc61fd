"""The broker side shared by the API and the worker: Celery configured from the one
:class:`~app.core.config.Settings`, and the block task by its name.

JSON only (never pickle); late acknowledgement with requeue when a pool child
dies, since a rerun of a block is harmless (results are upserted); one message
prefetched at a time; the queue is declared explicitly and no other is created.
No result backend: the store holds every result and decides completion.

The API sends tasks by name (:data:`TASK_RUN_BLOCK`) through :func:`celery_for`
and never imports the worker; the worker's app (:mod:`worker.celery_app`) is
configured from the same :func:`celery_config` and registers the task.
"""

from __future__ import annotations

import json

from celery import Celery
from kombu import Queue

from app.core.config import Settings

TASK_RUN_BLOCK = "ttbi.run_block"


def celery_config(settings: Settings) -> dict:
    return {
        "broker_url": settings.broker_url.get_secret_value(),
        "broker_connection_retry_on_startup": True,
        "broker_connection_max_retries": None,
        "broker_connection_timeout": 4.0,
        "broker_transport_options": {"visibility_timeout": settings.visibility_timeout,
                                     "socket_connect_timeout": 4.0, "socket_keepalive": True},
        "task_serializer": "json",
        "accept_content": ["json"],
        "result_serializer": "json",
        "event_serializer": "json",
        "result_accept_content": ["json"],
        "task_ignore_result": True,
        "task_store_errors_even_if_ignored": False,
        "task_acks_late": True,
        "task_reject_on_worker_lost": True,
        "task_time_limit": settings.task_time_limit,
        "task_soft_time_limit": settings.soft_time_limit,
        "task_queues": [Queue(settings.queue)],
        "task_default_queue": settings.queue,
        "task_create_missing_queues": False,
        "task_routes": {TASK_RUN_BLOCK: {"queue": settings.queue}},
        "worker_prefetch_multiplier": 1,
        "worker_concurrency": settings.worker_concurrency,
        "worker_send_task_events": False,
        "worker_disable_rate_limits": True,
        "worker_cancel_long_running_tasks_on_connection_loss": False,
    }


_apps: dict[str, Celery] = {}


def celery_for(settings: Settings) -> Celery:
    """The client Celery app of these settings, to send tasks by name and reach the broker (one per distinct
    configuration, so a test may use its own)."""
    config = celery_config(settings)
    key = json.dumps(config, sort_keys=True, default=str)
    if key not in _apps:
        celery = Celery("ttbi")
        celery.conf.update(config)
        _apps[key] = celery
    return _apps[key]
