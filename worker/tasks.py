"""Celery tasks: thin wrappers that pass ids to the plain functions of :mod:`worker.blocks`."""

from __future__ import annotations

from celery.exceptions import SoftTimeLimitExceeded

from app.core.config import get_settings
from app.core.queue import TASK_RUN_BLOCK
from worker import blocks
from worker.celery_app import celery_app


@celery_app.task(name=TASK_RUN_BLOCK, bind=True, ignore_result=True, acks_late=True, reject_on_worker_lost=True)
def run_block(self, block_id: int) -> str:
    """Run the speeds of one block that are not stored yet, storing each as it finishes."""
    return blocks.run_block(get_settings(), block_id, self.request.id, stop_errors=(SoftTimeLimitExceeded,))
