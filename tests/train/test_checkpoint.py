"""Checkpoint markers are read as data: one with fields of the wrong type is not a checkpoint."""

from __future__ import annotations

import json

import pytest

from recospec.train import checkpoint


def _marker(folder, name: str, meta) -> None:
    (folder / name).mkdir()
    (folder / name / checkpoint.MARKER).write_text(json.dumps(meta), encoding="utf-8")


GOOD = {"steps": 100, "wall_s": 12.5, "run": {"algo": "ppo"}}


@pytest.mark.parametrize("bad", [
    {**GOOD, "run": ["algo"]}, {**GOOD, "run": "algo-ppo"}, {**GOOD, "wall_s": "nan"},
    {**GOOD, "wall_s": -1.0}, {**GOOD, "wall_s": True}, {**GOOD, "steps": 1.5},
    {**GOOD, "steps": -3}, ["steps", 100],
])
def test_a_marker_with_fields_of_the_wrong_type_is_skipped(tmp_path, bad):
    _marker(tmp_path, "ckpt-000100", GOOD)
    _marker(tmp_path, "ckpt-000200", bad)
    found = checkpoint.all_checkpoints(tmp_path)
    assert [c.steps for c in found] == [100]  # resume goes on from the last good one
    assert checkpoint.latest(tmp_path).meta == GOOD
