"""The residual-ceiling example runs every controller and reports each row against the targets
(one scene, a short horizon; docs/results/ceiling.md is the real run)."""

import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("mujoco")

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "residual_ceiling.py"


def _module():
    spec = importlib.util.spec_from_file_location("residual_ceiling", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_controller_is_reported_with_bounded_numbers_and_a_verdict():
    ceiling = _module()
    controllers = ("base", "oracle", "recovery", "oracle_dispatched")
    rows = ceiling.ceiling("soda_can_disposal", ["can_held_not_released"], trials=1, horizon=40,
                           controllers=controllers, seed0=0)
    (row,) = rows
    assert row["weakness"] == "held_at_start" and row["horizon"] == 40
    for c in controllers:
        assert 0 <= row[c]["success"] <= 1
        assert 0 <= row[c]["fixed"] <= 1 and 0 <= row[c]["qscore"] <= 1
    assert row["base"]["fixed"] == 0  # it carries the can over the bin and never lets go
    assert row["oracle"]["fixed"] == 1 and row["recovery"]["fixed"] == 1
    table = ceiling.markdown(rows, controllers)
    assert "| soda_can_disposal | can_held_not_released | held_at_start | 40 | 1 |" in table
    assert table.rstrip().endswith("|") and "targets met" in table


def test_the_verdict_names_what_a_row_misses():
    ceiling = _module()
    row = {"base": {"success": 0.5}, "oracle": {"success": 0.9}, "recovery": {"success": 0.85}}
    assert ceiling.verdict(row) == ("no: base alone 0.50 > 0.40; full recovery 0.85 < 0.90")
    row["base"]["success"], row["recovery"]["success"] = 0.1, 0.95
    assert ceiling.verdict(row) == "yes"
