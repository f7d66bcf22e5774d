"""The residual-ceiling example runs and reports every controller (a tiny horizon)."""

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


def test_every_controller_is_reported_with_bounded_numbers():
    ceiling = _module()
    rows = ceiling.ceiling("soda_can_disposal", ["can_held_not_released"], trials=1, horizon=15,
                           xyz=0.25, gripper=0.5)
    assert [r["controller"] for r in rows] == list(ceiling.CONTROLLERS)
    assert all(0 <= r["success"] <= 1 and 0 <= r["qscore"] <= 1 for r in rows)
    assert rows[0]["active"] == 0  # the base alone never switches a residual on
    assert "| can_held_not_released | oracle residual | 1 |" in ceiling.markdown(rows)
