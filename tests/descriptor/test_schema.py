"""The descriptor JSON Schemas and ``recospec schema``.

Schemas are checked with the ``jsonschema`` package when it is installed (it is not a
dependency of recospec) and always with the small structural validator below, which knows
exactly the keywords these schemas use.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recospec.cli import main
from recospec.descriptor.reading import read_descriptor
from recospec.descriptor.schema import VALIDATION_SCHEMA, entity_labels, task_output_schema
from recospec.lang.loader import load, shipped_specs_dir

try:
    import jsonschema
except ImportError:  # pragma: no cover - depends on the machine
    jsonschema = None

USED_KEYWORDS = {
    "$schema", "title", "description", "type", "properties", "required", "additionalProperties",
    "items", "minItems", "maxItems", "enum", "const", "minimum", "maximum", "minLength", "pattern",
}
JSON_TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
    "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
    "integer": lambda v: (isinstance(v, int) and not isinstance(v, bool))
    or (isinstance(v, float) and v.is_integer()),
}


def tiny_errors(schema: dict, value, path: str = "$") -> list[str]:
    """Violations of ``schema`` by ``value``, for the keywords in USED_KEYWORDS only."""
    assert set(schema) <= USED_KEYWORDS, set(schema) - USED_KEYWORDS
    types = schema.get("type")
    if types is not None:
        types = [types] if isinstance(types, str) else types
        if not any(JSON_TYPES[t](value) for t in types):
            return [f"{path}: not {types}"]
    errors = []
    if "const" in schema and value != schema["const"]:
        errors.append(f"{path}: not const")
    if "enum" in schema and not any(value == e and type(value) is type(e) or
                                    (JSON_TYPES["number"](value) and JSON_TYPES["number"](e)
                                     and value == e) for e in schema["enum"]):
        errors.append(f"{path}: not in enum")
    if isinstance(value, str):
        if len(value) < schema.get("minLength", 0):
            errors.append(f"{path}: too short")
        if "pattern" in schema and not re.search(schema["pattern"], value):
            errors.append(f"{path}: pattern")
    if JSON_TYPES["number"](value):
        if "minimum" in schema and value < schema["minimum"]:
            errors.append(f"{path}: below minimum")
        if "maximum" in schema and value > schema["maximum"]:
            errors.append(f"{path}: above maximum")
    if isinstance(value, list):
        if len(value) < schema.get("minItems", 0) or len(value) > schema.get("maxItems", math.inf):
            errors.append(f"{path}: length")
        for i, item in enumerate(value):
            errors += tiny_errors(schema.get("items", {}), item, f"{path}[{i}]")
    if isinstance(value, dict):
        props = schema.get("properties", {})
        errors += [f"{path}.{k}: missing" for k in schema.get("required", []) if k not in value]
        for key, item in value.items():
            if key in props:
                errors += tiny_errors(props[key], item, f"{path}.{key}")
            elif schema.get("additionalProperties", True) is False:
                errors.append(f"{path}.{key}: not allowed")
    return errors


def tiny_valid(schema, value) -> bool:
    return not tiny_errors(schema, value)


def jsonschema_valid(schema, value) -> bool:
    return jsonschema.Draft202012Validator(schema).is_valid(value)


VALIDATORS = [pytest.param(tiny_valid, id="tiny")]
if jsonschema is not None:
    VALIDATORS.append(pytest.param(jsonschema_valid, id="jsonschema"))


SHIPPED = sorted(p for p in shipped_specs_dir().glob("*.reco") if p.name != "stdlib.reco")
LOADED = {path.name: load(path) for path in SHIPPED}


def shipped_tasks():
    """Every task of the shipped specs that load (a broken one fails its own test below)."""
    return [t for r in LOADED.values() if r.spec is not None for t in r.spec.tasks.values()]


@pytest.mark.parametrize("name", LOADED)
def test_shipped_specs_load_cleanly(name):
    result = LOADED[name]
    assert result.ok, [d.render() for d in result.diagnostics]


TASKS = shipped_tasks()


def correct_descriptor(task) -> dict:
    failure = task.failures[0]
    mask = failure.mask.vector if failure.mask else (1,) * len(task.components)
    labels = entity_labels(task)
    return {
        "task": task.name,
        "failure": failure.name,
        "stage": failure.stages[0].name if failure.stages else task.stages[0].name,
        "entities": labels[:3],
        "confidence": 0.9,
        "reward_mask": list(mask),
    }


# ---- the schemas themselves -------------------------------------------------------------------


@pytest.mark.skipif(jsonschema is None, reason="jsonschema is not installed")
@pytest.mark.parametrize("task", TASKS, ids=lambda t: t.name)
def test_schemas_are_valid_draft_2020_12(task):
    jsonschema.Draft202012Validator.check_schema(VALIDATION_SCHEMA)
    jsonschema.Draft202012Validator.check_schema(task_output_schema(task))


def test_shipped_tasks_include_the_three_of_the_paper():
    names = {t.name for t in TASKS}
    assert {"soda_can_disposal", "sorting_vegetables", "toolbox_organization"} <= names


@pytest.mark.parametrize("valid", VALIDATORS)
@pytest.mark.parametrize("task", TASKS, ids=lambda t: t.name)
def test_task_schema_accepts_a_correct_descriptor_and_rejects_wrong_ones(task, valid):
    schema = task_output_schema(task)
    good = correct_descriptor(task)
    assert valid(schema, good)
    assert read_descriptor(json.dumps(good))[1] == []  # what the schema allows, the reader reads
    k = len(task.components)
    wrong = {
        "short mask": {**good, "reward_mask": [1] * (k - 1)},
        "long mask": {**good, "reward_mask": [1] * (k + 1)},
        "non-binary mask": {**good, "reward_mask": [2] * k},
        "unknown failure": {**good, "failure": "not_a_failure_of_this_task"},
        "unknown stage": {**good, "stage": "not_a_stage"},
        "unknown entity": {**good, "entities": ["a unicorn"]},
        "other task": {**good, "task": "another_task"},
        "no task": {k: v for k, v in good.items() if k != "task"},
        "confidence above 1": {**good, "confidence": 1.5},
        "extra key": {**good, "why": "because"},
    }
    for name, descriptor in wrong.items():
        assert not valid(schema, descriptor), name


@pytest.mark.parametrize("task", TASKS, ids=lambda t: t.name)
def test_task_schema_lists_the_task_vocabulary(task):
    props = task_output_schema(task)["properties"]
    assert props["task"]["const"] == task.name
    assert props["failure"]["enum"] == [f.name for f in task.failures]
    assert props["stage"]["enum"] == [s.name for s in task.stages]
    mask = props["reward_mask"]
    assert mask["minItems"] == mask["maxItems"] == len(task.component_names)
    assert ", ".join(task.component_names) in mask["description"]
    labels = props["entities"]["items"]["enum"]
    assert len(labels) == len(set(labels))
    for entity in task.entities:
        assert {entity.name, *entity.aliases} <= set(labels)
    for klass in task.classes:
        assert {klass.name, *klass.instances, *klass.aliases} <= set(labels)
    assert set(task_output_schema(task)["required"]) == set(props)


def test_entity_labels_follow_declaration_order():
    task = next(t for t in TASKS if t.name == "sorting_vegetables")
    labels = entity_labels(task)
    assert labels[:5] == ["gripper", "robot gripper", "end effector", "hand", "broccoli"]
    assert labels.index("broccoli_3") < labels.index("corn") < labels.index("yellow_bowl")
    assert labels.count("red dish") == 1  # an alias two dishes share is listed once


descriptor_like = st.fixed_dictionaries(
    {},
    optional={
        "task": st.text(max_size=3) | st.none() | st.integers(),
        "failure": st.text(max_size=3) | st.booleans(),
        "stage": st.text(max_size=3),
        "entities": st.lists(st.text(max_size=3) | st.integers(), max_size=3) | st.text(max_size=2),
        "confidence": st.floats(-2, 2) | st.integers(-2, 2) | st.booleans() | st.text(max_size=2),
        "reward_mask": st.lists(st.integers(-1, 2) | st.booleans() | st.floats(-1, 2)
                                | st.none() | st.text(max_size=1), max_size=4),
        "extra": st.integers(),
    },
)


@pytest.mark.parametrize("valid", VALIDATORS)
@settings(max_examples=300, deadline=None)
@given(value=descriptor_like)
def test_validation_schema_agrees_with_the_reader(valid, value):
    """For finite JSON data, the written-down schema and read_descriptor accept the same things."""
    assert valid(VALIDATION_SCHEMA, value) == (read_descriptor(json.dumps(value))[1] == [])


# ---- the command ------------------------------------------------------------------------------


def run_cli(capsys, *argv):
    code = main(["schema", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_prints_a_shipped_task_schema(capsys):
    code, out, _ = run_cli(capsys, "--task", "soda_can_disposal")
    assert code == 0
    schema = json.loads(out)
    assert schema["properties"]["reward_mask"]["minItems"] == 4
    assert schema["properties"]["reward_mask"]["maxItems"] == 4
    assert schema["properties"]["task"]["const"] == "soda_can_disposal"
    assert out.startswith('{\n  "')  # indent 2


def test_cli_unknown_task_exits_2_with_the_known_names(capsys):
    code, out, err = run_cli(capsys, "--task", "juggling")
    assert code == 2 and out == ""
    assert "juggling" in err and "sorting_vegetables" in err and "toolbox_organization" in err


def test_cli_without_a_task_or_spec_exits_2(capsys):
    code, _, err = run_cli(capsys)
    assert code == 2 and "--task" in err and "soda_can_disposal" in err


def test_cli_validation_schema(capsys):
    code, out, _ = run_cli(capsys, "--validation")
    assert code == 0 and json.loads(out) == VALIDATION_SCHEMA
    assert run_cli(capsys, "--validation", "--task", "soda_can_disposal")[0] == 2


def test_cli_spec_with_one_task_needs_no_task_name(capsys):
    path = shipped_specs_dir() / "toolbox_organization.reco"
    code, out, _ = run_cli(capsys, "--spec", str(path))
    assert code == 0
    assert json.loads(out)["properties"]["task"]["const"] == "toolbox_organization"
    assert run_cli(capsys, "--spec", str(path), "--task", "soda_can_disposal")[0] == 2


def test_cli_spec_with_several_tasks_needs_a_task_name(capsys, tmp_path):
    path = tmp_path / "two.reco"  # imports resolve to the shipped specs
    path.write_text('import "soda_can_disposal.reco"\nimport "toolbox_organization.reco"\n')
    code, _, err = run_cli(capsys, "--spec", str(path))
    assert code == 2 and "soda_can_disposal" in err and "toolbox_organization" in err
    code, out, _ = run_cli(capsys, "--spec", str(path), "--task", "toolbox_organization")
    assert code == 0
    assert json.loads(out)["properties"]["task"]["const"] == "toolbox_organization"


def test_cli_broken_spec_prints_its_diagnostics_and_exits_2(capsys, tmp_path):
    path = tmp_path / "broken.reco"
    path.write_text("task {\n")
    code, out, err = run_cli(capsys, "--spec", str(path))
    assert code == 2 and out == ""
    assert "broken.reco:" in err


def test_the_installed_command_runs():
    proc = subprocess.run(
        [sys.executable, "-m", "recospec", "schema", "--task", "sorting_vegetables"],
        check=False, capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert "wrong_broccoli_receptacle" in json.loads(proc.stdout)["properties"]["failure"]["enum"]
