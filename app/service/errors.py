"""Why the service turns a request down, beside an invalid document (:class:`solver.CaseError`, a 422 with
the bad fields): :class:`Refused` carries the HTTP status and a fixed one-line ``detail`` that the API
answers as ``{"detail": ...}`` (one exception handler, :mod:`app.main`)."""

from __future__ import annotations


class Refused(Exception):
    """A request refused with ``status`` (404 not found, 409 not finished, 422, 429 too many) and ``detail``."""

    def __init__(self, status: int, detail: str):
        super().__init__(detail)
        self.status, self.detail = status, detail
