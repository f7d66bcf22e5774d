"""A library entry's files are data, checked before use: sizes, widths, finiteness, shapes.

Each case is an entry whose ``model.zip``, ``meta.json`` or ``vecnormalize.json`` was edited by
hand (or by someone else) so that loading it would allocate gigabytes, fill a policy with NaN,
or fail only later inside an evaluation worker; each must be refused at load with our error.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from gymnasium import spaces
from torch import nn

from recospec.train import safe_models
from recospec.train.actor import ResidualActor
from recospec.train.config import EntryKey
from recospec.train.library import LibraryError, PolicyLibrary
from recospec.train.policies import AsymmetricPPOPolicy

LATENT, STATE, ACTION = 6, 3, 4
KEY = EntryKey("soda_can_disposal", "dropped_can_on_ground", "M4", 0)


def _policy_state(width: int = 8) -> dict:
    obs = spaces.Dict({"latent": spaces.Box(-np.inf, np.inf, (LATENT,), np.float32),
                       "state": spaces.Box(-np.inf, np.inf, (STATE,), np.float32)})
    act = spaces.Box(-1.0, 1.0, (ACTION,), np.float32)
    policy = AsymmetricPPOPolicy(obs, act, lambda _: 0.0,
                                 net_arch={"pi": [width], "vf": [width]}, activation_fn=nn.Tanh)
    return policy.state_dict()


def _zip(path: Path, members: dict[str, object]) -> None:
    with zipfile.ZipFile(path, "w") as archive:
        for name, value in members.items():
            buf = io.BytesIO()
            torch.save(value, buf)
            archive.writestr(f"{name}.pth", buf.getvalue())


def _normalizer(mean=None, var=None, *, eps=1e-8, clip=10.0) -> dict:
    mean = [0.0] * LATENT if mean is None else mean
    var = [1.0] * LATENT if var is None else var
    return {"obs_rms": {"latent": {"mean": mean, "var": var, "count": 2.0}},
            "ret_rms": {"mean": 0.0, "var": 1.0, "count": 2.0}, "clip_obs": clip,
            "epsilon": eps, "norm_obs": True, "norm_obs_keys": ["latent"]}


def _entry(root: Path, *, state: dict | None = None, net_arch=(8,), normalizer=None):
    folder = root / KEY.relpath()
    folder.mkdir(parents=True)
    for path in [root, *folder.relative_to(root).parents]:
        (root / path).chmod(0o755)
    _zip(folder / "model.zip", {"policy": _policy_state() if state is None else state})
    meta = {"task": KEY.task, "failure": KEY.failure, "variant": KEY.variant, "seed": KEY.seed,
            "learner": "ppo", "steps": 32, "hyperparameters": {"net_arch": list(net_arch)},
            "residual_scales": {"xyz": 0.25, "gripper": 0.5}}
    (folder / "meta.json").write_text(json.dumps(meta), encoding="utf-8")
    if normalizer is not None:
        (folder / safe_models.NORMALIZER).write_text(json.dumps(normalizer), encoding="utf-8")
    return PolicyLibrary(root).get(KEY)


def test_a_well_formed_entry_loads_and_acts(tmp_path):
    actor = ResidualActor.from_entry(_entry(tmp_path, normalizer=_normalizer()))
    action = actor.act(np.zeros(LATENT))
    assert action.shape == (ACTION,) and np.all(np.isfinite(action))


def _refused(tmp_path, match: str, **kw) -> None:
    with pytest.raises(LibraryError, match=match):
        ResidualActor.from_entry(_entry(tmp_path, **kw))


def test_a_huge_size_read_off_an_empty_tensor_is_refused_before_allocation(tmp_path):
    state = _policy_state()
    state["mlp_extractor.policy_net.0.weight"] = torch.empty(0, 10 ** 12)  # latent 10^12, 0 bytes
    _refused(tmp_path, r"expected sizes in \[1, 65536\]", state=state)


@pytest.mark.parametrize("net_arch", [[10 ** 7, 10 ** 7], [0], list(range(1, 40)), []])
def test_net_arch_out_of_range_is_refused(tmp_path, net_arch):
    _refused(tmp_path, "expected hyperparameters.net_arch", net_arch=net_arch)


def test_net_arch_that_does_not_match_the_weights_is_refused_before_building(tmp_path):
    _refused(tmp_path, r"net_arch \[4096\].*found \[8\]", net_arch=[4096])


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_weights_are_refused(tmp_path, bad):
    state = _policy_state()
    state["action_net.weight"][0, 0] = bad
    _refused(tmp_path, "expected finite numbers", state=state)


def test_non_finite_optimizer_settings_are_refused(tmp_path):
    path = tmp_path / "model.zip"
    _zip(path, {"policy": _policy_state(),
                "policy.optimizer": {"state": {}, "param_groups": [{"lr": 3e-4, "eps": math.nan}]}})
    with pytest.raises(safe_models.ModelFileError, match="policy.optimizer.pth"):
        safe_models.read_weights(path, private=False)


@pytest.mark.parametrize("normalizer, match", [
    (_normalizer(mean=[0.0] * 3, var=[1.0] * 3), r"expected statistics of shape \(6,\)"),
    (_normalizer(eps=-1.0), "expected epsilon > 0 and clip_obs > 0"),
    (_normalizer(clip=-5.0), "expected epsilon > 0 and clip_obs > 0"),
    (_normalizer(var=[-1.0] * LATENT), "non-negative var"),
])
def test_normalization_statistics_that_cannot_fit_the_policy_are_refused(tmp_path, normalizer,
                                                                         match):
    _refused(tmp_path, match, normalizer=normalizer)


class _Stats:
    def __init__(self, n: int):
        self.mean, self.var, self.count = np.zeros(n), np.ones(n), 1e-4


class _Venv:
    def __init__(self):
        self.obs_rms = {"latent": _Stats(LATENT)}
        self.ret_rms = _Stats(1)


@pytest.mark.parametrize("stats", [{"mean": [0.0], "var": [-4.0], "count": 1.0},
                                   {"mean": [0.0], "var": [1.0], "count": -1e300},
                                   {"mean": [0.0], "var": [1.0], "count": 0}])
def test_resumed_statistics_must_be_a_variance_and_a_count(tmp_path, stats):
    doc = {"obs_rms": {"latent": {"mean": [0.0] * LATENT, "var": [1.0] * LATENT, "count": 2.0}},
           "ret_rms": stats}
    path = tmp_path / safe_models.NORMALIZER
    path.write_text(json.dumps(doc), encoding="utf-8")
    venv = _Venv()
    with pytest.raises(safe_models.ModelFileError, match="count > 0"):
        safe_models.restore_normalizer(venv, path, private=False)
    assert venv.ret_rms.count == 1e-4  # nothing was copied


class _Model:
    """What restore_model touches: SB3's set_parameters and SAC's entropy coefficient."""

    def __init__(self):
        self.log_ent_coef = torch.zeros(1, requires_grad=True)
        self.policy = nn.Linear(2, 2)

    def set_parameters(self, weights, exact_match, device):
        pass


@pytest.mark.parametrize("variables, match", [
    ({"policy.weight": torch.zeros(7)}, "unexpected pytorch variable 'policy.weight'"),
    ({"log_ent_coef": torch.zeros(3)}, r"log_ent_coef of shape \(3,\)"),
    ([1, 2], "not a dict"),
])
def test_pytorch_variables_are_only_the_entropy_coefficient_with_its_shape(tmp_path, variables,
                                                                           match):
    path = tmp_path / "model.zip"
    _zip(path, {"policy": _policy_state(), "pytorch_variables": variables})
    model = _Model()
    with pytest.raises(safe_models.ModelFileError, match=match):
        safe_models.restore_model(model, path, private=False)
    assert model.policy.weight.shape == (2, 2)


def test_the_entropy_coefficient_is_restored(tmp_path):
    path = tmp_path / "model.zip"
    _zip(path, {"policy": _policy_state(), "pytorch_variables": {"log_ent_coef": torch.ones(1)}})
    model = _Model()
    safe_models.restore_model(model, path, private=False)
    assert float(model.log_ent_coef.detach()) == 1.0
