"""The JSON Schemas the project ships: the case's (generated from the models), the study's and the results'.
Every shipped example names its schema with ``$schema`` (for editors), validates against it, and is accepted
by ttbi, which refuses every other unknown field."""

import json

import jsonschema
import pytest
from conftest import ROOT, case_dict

from solver import study
from solver.case import CaseError, parse_case
from solver.case.schema import case_json_schema
from solver.post.results import results_schema

EXAMPLES = sorted((ROOT / "examples").glob("*/*.json"))
CASES = [p for p in EXAMPLES if p.parent.name in ("cases", "checks")]
STUDIES = [p for p in EXAMPLES if p.parent.name == "studies"]


@pytest.mark.parametrize("path", CASES + STUDIES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_shipped_examples_name_their_schema_and_validate(path):
    document = json.loads(path.read_text(encoding="utf-8"))
    schema_file = (path.parent / document["$schema"]).resolve()
    schema = json.loads(schema_file.read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(document, schema)
    if path in CASES:
        assert schema_file == ROOT / "docs" / "schemas" / "case.schema.json" and schema == case_json_schema()
        assert parse_case(document).name == document["name"]
    else:
        assert schema_file.name == "study.schema.json"
        _, variants = study.expand(document)
        assert len(variants) == len(document["variations"])


def test_dollar_schema_is_the_only_unknown_field_accepted():
    case = case_dict("lou2007-verification")
    assert "$schema" in case and parse_case(case).model_dump(mode="json").get("$schema") is None
    with pytest.raises(CaseError) as err:
        parse_case({**case, "spam": 1})
    assert [e["path"] for e in err.value.errors] == ["$.spam"]
    with pytest.raises(CaseError) as err:
        parse_case({**case, "$schema": 3})
    assert [e["path"] for e in err.value.errors] == ["$.$schema"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**case, "spam": 1}, case_json_schema())
    with pytest.raises(CaseError) as err:
        study.expand({"name": "s", "base_example": "lou2007-verification", "spam": 1,
                      "variations": [{"label": "a", "set": {}}]})
    assert [e["path"] for e in err.value.errors] == ["$.spam"]


def test_the_results_schema_refuses_keys_it_does_not_declare():
    schema = results_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    minimal = {"schema": "ttbi.results/1", "case_name": "c", "bridge_modes": [], "speeds": [], "monitors": {},
               "contact": {"unit": "N", "min_force": [], "max_force": []}, "warnings": [],
               "solver": {"version": "0", "n_dof": 1}}
    jsonschema.validate(minimal, schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**minimal, "undeclared": 1}, schema)
