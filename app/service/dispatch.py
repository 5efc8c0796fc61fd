"""Sending blocks to the queue, by task name (:data:`app.core.queue.TASK_RUN_BLOCK`): always after the job
and its blocks are committed."""

from __future__ import annotations

import logging

from app.core import store
from app.core.config import Settings
from app.core.db import session_scope
from app.core.queue import TASK_RUN_BLOCK, celery_for

log = logging.getLogger(__name__)


def send_blocks(settings: Settings, block_ids: list[int]) -> list[int]:
    """Send one message per block id; record those sent.  A broker that is down is logged, not raised:
    the blocks stay ``pending`` and the reaper sends them when the broker is back."""
    sent: list[int] = []
    celery_app = celery_for(settings)
    try:
        with celery_app.connection_for_write() as connection:
            connection.ensure_connection(max_retries=1, interval_start=0, interval_step=0.2, timeout=2)
            for block_id in block_ids:
                celery_app.send_task(TASK_RUN_BLOCK, args=[block_id], queue=settings.queue, connection=connection,
                                     retry=False)
                sent.append(block_id)
    except Exception as exc:  # kombu/redis raise many kinds; none may fail the caller
        log.warning("broker unavailable, %d block(s) left for the reaper: %s: %s",
                    len(block_ids) - len(sent), type(exc).__name__, exc)
    if sent:
        with session_scope(settings, write=True) as session:
            store.mark_sent(session, sent)
    return sent
