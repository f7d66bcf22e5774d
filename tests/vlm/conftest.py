"""Fixtures of the VLM tests: the soda-can spec and task, small frames."""

from __future__ import annotations

import numpy as np
import pytest
from vlm_helpers import TASK

from recospec.lang.specindex import spec_for


@pytest.fixture(scope="session")
def spec():
    loaded = spec_for(TASK)
    assert loaded is not None
    return loaded


@pytest.fixture(scope="session")
def task(spec):
    return spec.tasks[TASK]


@pytest.fixture
def frames():
    """Five distinct 16x16 RGB frames of noise."""
    rng = np.random.default_rng(0)
    return [rng.integers(0, 256, size=(16, 16, 3), dtype=np.uint8) for _ in range(5)]
