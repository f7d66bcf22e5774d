"""A backend is one object per process: copies and pickles give it back (the reward compares
backends by identity, and ``env.spec.make()`` deep-copies rewards)."""

from __future__ import annotations

import copy
import pickle

import pytest

from recospec.engine.backends import ARRAY, SCALAR


@pytest.mark.parametrize("backend", [SCALAR, ARRAY], ids=lambda b: b.name)
def test_copies_and_pickles_of_a_backend_are_the_backend(backend):
    assert copy.copy(backend) is backend
    assert copy.deepcopy({"b": [backend]})["b"][0] is backend
    assert pickle.loads(pickle.dumps(backend)) is backend


def test_the_torch_backend_too():
    pytest.importorskip("torch")
    from recospec.engine.torch_backend import TORCH

    assert copy.deepcopy(TORCH) is TORCH and pickle.loads(pickle.dumps(TORCH)) is TORCH
