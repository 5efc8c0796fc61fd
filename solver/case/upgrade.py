"""Stored case documents keep their meaning when the case schema grows.

A store (the service's ``cases`` table) keeps each case as the JSON of its parsed form, defaults filled in
(``Case.model_dump``), so a later default cannot change what a stored case means.  A field added later is
absent from the documents stored before it; :func:`upgrade_stored_case` gives such a document what makes it
run as it ran when it was stored:

* no ``contact`` field (stored before the wheel–rail contact model and the rail mesh of its own): the
  paper's preset, ``"preset": "paper"`` (rigid contact, rail mesh = deck mesh, the paper's entry at x = 0,
  the case's time steps as given), the physics every case had then.
"""

from __future__ import annotations

from solver.case.schema import Case

#: The field whose absence dates a stored document before the contact model, and the preset it then runs as.
CONTACT_FIELD, PAPER_PRESET = "contact", {"preset": "paper"}


def upgrade_stored_case(document: dict) -> dict:
    """The stored case ``document`` as it is to be parsed today (module docstring); unchanged when it is
    current.  The document given is not modified."""
    if CONTACT_FIELD not in Case.model_fields:  # the schema predates the field: every document is current
        return document
    if CONTACT_FIELD in document or "preset" in document:
        return document
    return {**document, **PAPER_PRESET}
