"""Stored cases keep their meaning (issue 9, item 3), on SQLite and PostgreSQL: a case is stored with its defaults
filled in, and a case document stored before a change of the case schema is read back through
:func:`solver.case.upgrade_stored_case` (the ``cases.document`` column type), by the API and the worker alike."""

from __future__ import annotations

import json

import pytest
from sqlalchemy import text

import solver
from app.core import cache, store
from app.core.config import Settings
from app.core.db import CaseRow, create_schema, session_scope
from app.service.jobs import store_case
from solver.case import Case, upgrade_stored_case
from worker.blocks import model_for

from .support import VERIFICATION


@pytest.fixture(scope="module")
def settings(database_url) -> Settings:
    s = Settings(database_url=database_url)
    create_schema(s)
    return s


def raw_document(settings: Settings, case_id: str) -> dict:
    """The JSON in the table, read without the column type."""
    with session_scope(settings) as session:
        value = session.execute(text("SELECT document FROM cases WHERE id = :id"), {"id": case_id}).scalar_one()
    return json.loads(value) if isinstance(value, str) else value


def test_a_case_is_stored_with_its_defaults_filled_in(settings):
    minimal = {k: v for k, v in VERIFICATION.items() if k not in ("$schema", "monitors")}
    minimal["analysis"] = {"speeds": VERIFICATION["analysis"]["speeds"]}  # integrator, time steps: defaults
    case = solver.parse_case(minimal)
    row = store_case(settings, case, "owner-a")
    stored = raw_document(settings, row.id)
    assert stored == case.model_dump(mode="json")
    assert stored["analysis"]["integrator"] == {"method": "wilson_theta", "theta": 1.4}
    assert stored["analysis"]["time_steps"] == 2000 and stored["analysis"]["convergence_check"] is False
    assert upgrade_stored_case(stored) == stored  # a current document needs nothing
    with session_scope(settings) as session:
        assert store.get_case(session, row.id, "owner-a").document == stored


def test_a_case_stored_before_the_contact_model_is_read_back_upgraded(settings):
    """A document as release 0.1 stored it (no ``contact`` field), written straight into the table: the API's
    store and a worker read it back as :func:`upgrade_stored_case` makes it (``"preset": "paper"`` once the
    schema has the contact model), and it parses to the same case in both."""
    old = solver.parse_case(VERIFICATION).model_dump(mode="json")
    old.pop("contact", None)
    old.pop("preset", None)
    with session_scope(settings, write=True) as session:
        case_id = store.add_case(session, old, None).id
    assert raw_document(settings, case_id) == old  # stored as given
    with session_scope(settings) as session:
        read = store.get_case(session, case_id, None).document
    assert read == upgrade_stored_case(old)
    if "contact" in Case.model_fields:
        assert read == {**old, "preset": "paper"}
    cache.forget()
    model = model_for(settings, case_id, 0)  # the worker's path: the stored case from the store, parsed
    assert model.case == solver.parse_case(read)
    with session_scope(settings) as session:
        assert session.get(CaseRow, case_id).document == read
