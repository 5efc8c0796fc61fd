"""The reaper: sends again what a failure lost.

It runs in a thread of every API process, one pass at a time across all of
them (a lease in the store's ``locks`` table).  Not in the worker: its main
process forks pool children at any time and must hold no SQLite connection.  Each pass fails
the jobs whose blocks keep dying, finishes jobs whose speeds are all stored,
and sends the blocks that are pending (never delivered), whose lease expired
(their worker died), or that were sent long ago and never started (their
message was lost: a Redis restart without persistence).  See
:func:`app.core.store.reap`.
"""

from __future__ import annotations

import logging
import os
import socket
import threading

from app.core import store
from app.core.config import Settings
from app.core.db import session_scope
from app.service.dispatch import send_blocks

log = logging.getLogger(__name__)

LOCK = "reaper"


def reap_once(settings: Settings, holder: str) -> list[int] | None:
    """One pass; returns the block ids sent, or None when another process holds the reaper lock."""
    with session_scope(settings, write=True) as session:
        if not store.acquire_lock(session, LOCK, holder, ttl=3 * settings.reaper_interval):
            return None
    with session_scope(settings, write=True) as session:
        due = store.reap(session, settings)
    if due:
        log.warning("reaper: sending %d block(s) again: %s", len(due), due)
        return send_blocks(settings, due)
    return []


class Reaper(threading.Thread):
    _running: dict[str, Reaper] = {}
    _guard = threading.Lock()

    def __init__(self, settings: Settings, name: str):
        super().__init__(name=f"ttbi-reaper-{name}", daemon=True)
        self.settings = settings
        self.holder = f"{socket.gethostname()}:{os.getpid()}:{name}"
        self.stopping = threading.Event()

    def run(self) -> None:
        while not self.stopping.wait(self.settings.reaper_interval):
            try:
                reap_once(self.settings, self.holder)
            except Exception:  # the store may be briefly unavailable; try again next pass
                log.exception("reaper pass failed")

    @classmethod
    def start_once(cls, settings: Settings, name: str) -> Reaper:
        with cls._guard:
            if name not in cls._running:
                cls._running[name] = reaper = cls(settings, name)
                reaper.start()
            return cls._running[name]

    @classmethod
    def stop_all(cls) -> None:
        with cls._guard:
            for reaper in cls._running.values():
                reaper.stopping.set()
            cls._running.clear()
