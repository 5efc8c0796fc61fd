"""solver.case.upgrade_stored_case: a stored case document without the contact field (stored before the contact
model) runs as the paper preset; a current document is left as it is, and nothing given is modified."""

import copy

from conftest import case_dict

from solver.case import Case, parse_case, upgrade_stored_case


def test_a_document_without_contact_runs_as_the_paper_preset_and_a_current_one_is_kept():
    current = parse_case(case_dict("lou2007-ex1-full")).model_dump(mode="json")
    old = {k: v for k, v in current.items() if k not in ("contact", "preset")}
    given = copy.deepcopy(old)
    upgraded = upgrade_stored_case(old)
    assert old == given  # not modified
    if "contact" in Case.model_fields:  # the schema has the contact model: the old document is dated by its absence
        assert upgraded == {**old, "preset": "paper"}
        assert upgrade_stored_case({**old, "preset": "paper"}) == {**old, "preset": "paper"}
    else:  # before the contact model every document is current
        assert upgraded is old
    assert upgrade_stored_case(current) == current
    parse_case(upgraded)  # and it parses
