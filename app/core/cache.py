"""Speed-independent work kept per process, shared by the API and the worker.

* :func:`stored_case` — a stored case parsed (:func:`solver.parse_case`), by its id: a stored case never changes;
* :func:`model_of` — the model of a case (:func:`solver.build_model`), by the case's content: the one model
  cache of the service (the API sizes jobs and solves time histories with it, a worker solves speeds);
* :func:`summary_of` — the case's summary (:func:`solver.case_summary`: modes, static reference, warnings).

Each is a small thread-safe least-recently-used cache; a forked worker child
starts with empty ones (:func:`forget`).
"""

from __future__ import annotations

import hashlib
import json
import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import solver

CACHE_SIZE = 32
MODEL_CACHE_SIZE = 16


class LRU:
    """A small thread-safe least-recently-used cache."""

    def __init__(self, size: int = CACHE_SIZE):
        self.size, self.items, self.lock = size, OrderedDict(), threading.Lock()

    def get(self, key: str, make: Callable[[], Any]) -> Any:
        """The value of ``key``, made (outside the lock) if it is not kept."""
        with self.lock:
            if key in self.items:
                self.items.move_to_end(key)
                return self.items[key]
        value = make()
        with self.lock:
            self.items[key] = value
            while len(self.items) > self.size:
                self.items.popitem(last=False)
        return value

    def peek(self, key: str) -> Any:
        """The value of ``key`` if it is kept, else None (nothing is made)."""
        with self.lock:
            return self.items.get(key)

    def clear(self) -> None:
        with self.lock:
            self.items.clear()


def canonical_hash(data: Any) -> str:
    """SHA-256 of the JSON of ``data`` with sorted keys: equal documents, equal hashes."""
    return hashlib.sha256(json.dumps(data, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


_cases, _models, _summaries = LRU(), LRU(MODEL_CACHE_SIZE), LRU()


def case_key(case: solver.Case) -> str:
    return canonical_hash(case.model_dump(mode="json"))


def stored_case(case_id: str, document: Callable[[], dict]) -> solver.Case:
    """The stored case ``case_id`` parsed; ``document`` gives its stored document when it is not kept."""
    return _cases.get(case_id, lambda: solver.parse_case(document()))


def model_of(case: solver.Case) -> solver.Model:
    """The model of ``case``, built once per process per case content."""
    return _models.get(case_key(case), lambda: solver.build_model(case))


def summary_of(case: solver.Case) -> dict:
    """The summary of ``case`` (of its model), computed once per process per case content."""
    return _summaries.get(case_key(case), lambda: solver.case_summary(model_of(case)))


def forget() -> None:
    """Drop everything kept (a forked worker child: its parent's entries are not its own)."""
    for cache in (_cases, _models, _summaries):
        cache.clear()
