"""The torch backend equals the numpy backend (float64, bit for bit) on random batches.

Every accepted example descriptor of the three paper tasks, in M3, M4 and the potential
variant, is reset on a random batched trigger and stepped on random batches whose values
include extremes (huge, tiny, infinite, NaN) with random residual actions: totals, every term's
potentials, deltas, gates and contributions, the penalties, the tracked stages and what they
paid must agree, and a trigger one backend rejects the other rejects with the same reasons.
Also: the backend follows the state's type or is chosen, rows re-triggered on tensors keep the
other rows, and torch is never imported by numpy use.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from states import ROOT, TASK_FILES, spec_of, stack, states

from recospec.errors import DescriptorError, StateError
from recospec.reward.settle import compile_descriptor

torch = pytest.importorskip("torch")

EXAMPLES = ROOT / "examples" / "descriptors"
CASES = [
    (task, path.name)
    for task in sorted(TASK_FILES)
    for path in sorted((EXAMPLES / task).glob("accepted_*.json"))
]
EXTREME = st.one_of(
    st.floats(-3, 3),
    st.sampled_from([0.0, -0.0, 1e-300, 1e-9, -1e-9, 1e300, -1e300, math.inf, -math.inf,
                     math.nan, 0.04]),
)
ACTION = st.one_of(st.floats(-1, 1), st.sampled_from([0.0, -0.0, 1e200, -1e200, math.inf,
                                                      math.nan]))


def tensors(state: dict) -> dict:
    def conv(v):
        return torch.as_tensor(np.asarray(v))

    return {c: {k: ({kk: conv(vv) for kk, vv in v.items()} if isinstance(v, dict) else conv(v))
                for k, v in table.items()} for c, table in state.items()}


def host(x):
    return x.cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)


def assert_same(a, b, what: str) -> None:
    """The same bits (NaN where NaN, the sign of a zero): float64 on the CPU is exact."""
    assert isinstance(b, torch.Tensor), f"{what}: expected a tensor from the torch backend"
    x, y = host(b), np.broadcast_to(host(a), host(b).shape)
    np.testing.assert_array_equal(x, y, err_msg=what)  # NaN equals NaN here
    numbers = ~np.isnan(x)
    np.testing.assert_array_equal(np.signbit(x[numbers]), np.signbit(y[numbers]), err_msg=what)


def assert_outputs_equal(x, y) -> None:
    assert_same(x.total, y.total, "total")
    assert set(x.terms) == set(y.terms)
    for name, t in x.terms.items():
        for field in ("phi", "next_phi", "delta", "gate", "contribution"):
            assert_same(getattr(t, field), getattr(y.terms[name], field), f"{name}.{field}")
    assert set(x.penalties) == set(y.penalties)
    for name, value in x.penalties.items():
        assert_same(value, y.penalties[name], f"penalty {name}")
    if x.next_stage is None:
        assert y.next_stage is None
    else:
        assert np.array_equal(host(x.stage), host(y.stage))
        assert np.array_equal(host(x.next_stage), host(y.next_stage))
        assert_same(x.stage_reward, y.stage_reward, "stage_reward")
    if x.potential is not None:
        for a, b in zip(x.potential, y.potential):
            assert_same(a, b, "potential")
    assert set(x.as_info()) == set(y.as_info())


@pytest.mark.parametrize("backend", ["torch", "auto"])
@pytest.mark.parametrize("variant", ["M3", "M4", "potential"])
@pytest.mark.parametrize("task, example", CASES)
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), n=st.integers(1, 4))
def test_torch_equals_numpy_on_random_batches(task, example, variant, backend, data, n):
    """backend="torch": torch's own kernels; "auto" on CPU tensors: numpy on views of them,
    given back as tensors. Both must give numpy's bits."""
    desc = json.loads((EXAMPLES / task / example).read_text())
    spec = spec_of(task)
    trigger = stack([data.draw(states(task)) for _ in range(n)])
    a = compile_descriptor(spec, desc, variant=variant)
    b = compile_descriptor(spec, desc, variant=variant)
    b.backend = backend
    try:
        a.reset(trigger)
    except DescriptorError as exc:
        with pytest.raises(DescriptorError) as other:
            b.reset(tensors(trigger))
        assert other.value.rejection.codes == exc.rejection.codes
        return
    b.reset(tensors(trigger))
    assert b.io_backend.name == "torch" and a.io_backend.name == "numpy"
    assert b._xp.name == ("torch" if backend == "torch" else "numpy")  # the kernels that ran
    state = trigger
    for t in range(3):
        nxt = stack([data.draw(states(task, coords=EXTREME)) for _ in range(n)])
        action = np.array([[data.draw(ACTION) for _ in range(4)] for _ in range(n)])
        if t == 1:  # the two-state call, the others streaming
            x, y = a(state, action, nxt), b(tensors(state), torch.as_tensor(action), tensors(nxt))
        else:
            x, y = a.step(action, nxt), b.step(torch.as_tensor(action), tensors(nxt))
        assert_outputs_equal(x, y)
        assert np.array_equal(host(a.stage), host(b.stage)) if a.stage is not None else True
        state = nxt


def _can_rewards():
    desc = json.loads((EXAMPLES / "soda_can_disposal" / "accepted_fallen_can_on_table.json")
                      .read_text())
    return spec_of("soda_can_disposal"), desc


def can_batch(n: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    pos = {e: rng.uniform(-1, 1, (n, 3)) for e in ("gripper", "can_1", "can_2", "can_3",
                                                     "trash_can", "table")}
    for e in ("can_1", "can_2", "can_3"):
        pos[e][:, 2] = 0.43  # lying on the table: the failure's filter holds
    grasp = {"gripper": {e: rng.uniform(0, 1, n) for e in ("can_1", "can_2", "can_3")}}
    return {"pos": pos, "grasp": grasp}


def test_the_backend_follows_the_state_or_the_choice():
    spec, desc = _can_rewards()
    s0, s1 = can_batch(6, 0), can_batch(6, 1)
    auto = compile_descriptor(spec, desc)
    auto.reset(tensors(s0))
    assert isinstance(auto.step(None, tensors(s1)).total, torch.Tensor)
    with pytest.raises(StateError, match="torch"):
        auto.step(None, s1)  # numpy after a tensor reset: say so
    chosen = compile_descriptor(spec, desc)
    chosen.backend = "torch"
    chosen.reset(s0)  # numpy values read as tensors
    out = chosen.step(np.zeros((6, 4)), s1)
    assert isinstance(out.total, torch.Tensor) and out.total.dtype == torch.float64
    plain = compile_descriptor(spec, desc)
    plain.backend = "numpy"
    plain.reset(tensors(s0))  # CPU tensors read as numpy
    ref = plain.step(np.zeros((6, 4)), tensors(s1))
    assert isinstance(ref.total, np.ndarray)
    np.testing.assert_allclose(out.total.numpy(), ref.total, rtol=1e-12)


def test_reset_rows_on_tensors_keeps_the_other_rows():
    spec, desc = _can_rewards()
    s0, s1, s2 = can_batch(5, 0), can_batch(5, 1), can_batch(5, 2)
    a, b = compile_descriptor(spec, desc), compile_descriptor(spec, desc)
    a.reset(s0)
    b.reset(tensors(s0))
    act = np.random.default_rng(3).normal(size=(5, 4))
    for r, conv in ((a, lambda s: s), (b, tensors)):
        r.step(act if r is a else torch.as_tensor(act), conv(s1))
        r.reset_rows([1, 3], conv(s2))
    assert_outputs_equal(a.step(act, s2), b.step(torch.as_tensor(act), tensors(s2)))


def test_numpy_use_never_imports_torch():
    code = (
        "import sys, json, numpy as np; import recospec; "
        "from recospec.reward.settle import compile_descriptor; "
        "from recospec.lang.specindex import spec_for; import recospec.gym; "
        f"desc = json.loads(open({str(EXAMPLES / 'soda_can_disposal' / 'accepted_fallen_can_on_table.json')!r}).read()); "
        "r = compile_descriptor(spec_for('soda_can_disposal'), desc); "
        "pos = {e: np.zeros((3, 3)) for e in ('gripper', 'can_1', 'can_2', 'can_3', 'trash_can')}; "
        "[p.__setitem__((slice(None), 2), 0.43) for e, p in pos.items() if e.startswith('can')]; "
        "s = {'pos': pos, 'grasp': {'gripper': {c: np.zeros(3) for c in ('can_1', 'can_2', 'can_3')}}}; "
        "r.reset(s); r.step(np.zeros((3, 4)), s); "
        "print([m for m in ('torch', 'mujoco', 'gymnasium') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"
