"""Class 4: a policy library entry runs no code when loaded, and only the user's own is read.

The attacks: a pickled ``vecnormalize.pkl``, ``rng.pkl`` or replay buffer, or a cloudpickled
member of ``model.zip``'s ``data``, that runs code when unpickled (the fingerprint in
``meta.json`` does not help: an attacker copies it); entries of another user, or in folders
others may write; temp files with predictable names written through planted symlinks.
"""

from __future__ import annotations

import base64
import json
import os
import pickle
import shutil
import zipfile
from pathlib import Path

import pytest

for _module in ("torch", "stable_baselines3", "gymnasium", "mujoco"):
    pytest.importorskip(_module)

import numpy as np

import recospec
from recospec.errors import RecoError
from recospec.train.actor import load_actor
from recospec.train.config import EntryKey, TrainConfig
from recospec.train.library import LibraryError, PolicyLibrary
from recospec.train.trainer import train

ROOT = Path(__file__).resolve().parents[2]
SPEC = recospec.load_spec(ROOT / "specs/soda_can_disposal.reco")
TASK, FAILURE = "soda_can_disposal", "fallen_can_on_table"
BASE = "recospec.train.trainer:scripted_base"
TINY = {"n_envs": 1, "n_steps": 32, "batch_size": 32, "n_epochs": 1, "net_arch": [16, 16]}


class _Payload:
    """Unpickling this creates ``marker``: proof that a file's code ran."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def _config(library: Path, **kw) -> TrainConfig:
    args = {"task": TASK, "failure": FAILURE, "variant": "M4", "steps": 32, "seed": 0,
            "library": str(library), "checkpoint_every": 10_000, "episode_steps": 20,
            "progress": False, "tensorboard": False, "overrides": dict(TINY)}
    args.update(kw)
    return TrainConfig(**args)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    lib = tmp_path_factory.mktemp("lib")
    entry = train(_config(lib), base=BASE)
    return lib, entry


def _poison_model(zip_path: Path, marker: Path) -> None:
    """Rewrite ``model.zip`` so that SB3's loader would run ``_Payload`` from its ``data``."""
    payload = base64.b64encode(pickle.dumps(_Payload(marker))).decode()
    with zipfile.ZipFile(zip_path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    data = json.loads(members["data"])
    for key in ("observation_space", "action_space", "lr_schedule", "policy_class"):
        data[key] = {":type:": "<class 'object'>", ":serialized:": payload}
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(zip_path, "w") as zf:
        for name, body in members.items():
            zf.writestr(name, body)


def _copy(trained, tmp_path) -> tuple[Path, Path]:
    lib, entry = trained
    copy = tmp_path / "lib"
    shutil.copytree(lib, copy)
    return copy, PolicyLibrary(copy).path(entry.key)


def test_loading_an_entry_runs_none_of_its_code(trained, tmp_path):
    lib, folder = _copy(trained, tmp_path)
    marker = tmp_path / "pwned"
    _poison_model(folder / "model.zip", marker)
    for name in ("vecnormalize.pkl", "rng.pkl", "replay_buffer.pkl"):
        (folder / name).write_bytes(pickle.dumps(_Payload(marker)))
    key = EntryKey(TASK, FAILURE, "M4", 0)
    try:
        actor = load_actor(PolicyLibrary(lib), key, SPEC)
    except RecoError:
        actor = None  # refusing is fine; running the payload is not
    assert not marker.exists()
    if actor is not None:
        a = actor.act(np.zeros(actor._latent_shape))
        assert a.shape == (4,) and np.all(np.abs(a) <= 1)


def test_resuming_a_checkpoint_runs_none_of_its_code(trained, tmp_path):
    _lib, entry = trained
    fresh = tmp_path / "lib"
    key = EntryKey(TASK, FAILURE, "M4", 0)
    ckpt = PolicyLibrary(fresh).path(key) / "checkpoints" / "ckpt-0000000032"
    ckpt.mkdir(parents=True)
    shutil.copyfile(entry.path / "model.zip", ckpt / "model.zip")
    marker = tmp_path / "pwned"
    _poison_model(ckpt / "model.zip", marker)
    (ckpt / "checkpoint.json").write_text('{"steps": 32}')
    train(_config(fresh, steps=64, resume=True), base=BASE)  # resumes: data only
    assert not marker.exists()
    assert PolicyLibrary(fresh).get(key).steps == 64
    # the same checkpoint with the pickles an older recospec wrote: refused, never unpickled
    shutil.rmtree(PolicyLibrary(fresh).path(key))
    ckpt.mkdir(parents=True)
    shutil.copyfile(entry.path / "model.zip", ckpt / "model.zip")
    (ckpt / "checkpoint.json").write_text('{"steps": 32}')
    for name in ("vecnormalize.pkl", "rng.pkl"):
        (ckpt / name).write_bytes(pickle.dumps(_Payload(marker)))
    with pytest.raises(RecoError, match="never loaded"):
        train(_config(fresh, steps=64, resume=True), base=BASE)
    assert not marker.exists()


@pytest.mark.parametrize("where", ["entry", "parent", "root", "meta_link", "meta_mode"])
def test_entries_others_may_write_are_refused_unless_trusted(trained, tmp_path, where,
                                                             monkeypatch):
    lib, folder = _copy(trained, tmp_path)
    key = EntryKey(TASK, FAILURE, "M4", 0)
    if where == "entry":
        os.chmod(folder, 0o777)
    elif where == "parent":
        os.chmod(folder.parent.parent, 0o775)
    elif where == "root":
        os.chmod(lib, 0o777)
    elif where == "meta_link":
        (tmp_path / "meta.json").write_bytes((folder / "meta.json").read_bytes())
        (folder / "meta.json").unlink()
        (folder / "meta.json").symlink_to(tmp_path / "meta.json")
    else:
        os.chmod(folder / "meta.json", 0o666)
    monkeypatch.delenv("RECOSPEC_TRUST_LIBRARY", raising=False)
    with pytest.raises(LibraryError, match="trust-library"):
        load_actor(PolicyLibrary(lib), key, SPEC)
    assert [e.key for e in PolicyLibrary(lib).entries()] == []
    assert PolicyLibrary(lib).unreadable()  # shown, not skipped silently
    monkeypatch.setenv("RECOSPEC_TRUST_LIBRARY", "1")
    actor = load_actor(PolicyLibrary(lib), key, SPEC)
    assert actor.act(np.zeros(actor._latent_shape)).shape == (4,)


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0,
                    reason="giving a file to another user needs root")
def test_an_entry_another_user_owns_is_refused(trained, tmp_path, monkeypatch):
    lib, folder = _copy(trained, tmp_path)
    monkeypatch.delenv("RECOSPEC_TRUST_LIBRARY", raising=False)
    os.chown(folder / "meta.json", 54321, 54321)
    with pytest.raises(LibraryError, match="owned by user id 54321"):
        load_actor(PolicyLibrary(lib), EntryKey(TASK, FAILURE, "M4", 0), SPEC)


def test_writes_never_follow_planted_links(trained, tmp_path):
    lib, folder = _copy(trained, tmp_path)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    # every name an older recospec's temporaries could take in this process
    for name in (f".meta.json.tmp-{os.getpid()}", ".lock"):
        target = folder / name
        target.unlink(missing_ok=True)
        target.symlink_to(victim)
    library = PolicyLibrary(lib)
    key = EntryKey(TASK, FAILURE, "M4", 0)
    try:
        library.record_evaluation(key, "x", {"success_rate": 0.5})
    except RecoError:
        pass  # refusing the planted lock is fine
    assert victim.read_text() == "precious\n"
    meta = json.loads((folder / "meta.json").read_text())
    assert meta.get("evaluation", {}).get("x", {"success_rate": 0.5}) == {"success_rate": 0.5}


def test_meta_json_is_data_of_the_right_types(trained, tmp_path):
    lib, folder = _copy(trained, tmp_path)
    meta = json.loads((folder / "meta.json").read_text())
    for field, bad in (("steps", "64"), ("seed", True), ("learner", ["ppo"]),
                       ("evaluation", []), ("steps", 10 ** 400), ("task", "../../elsewhere")):
        text = json.dumps({**meta, field: bad}) if field != "steps" or bad != 10 ** 400 else \
            json.dumps(meta).replace('"steps": 32', '"steps": 1' + "0" * 400)
        (folder / "meta.json").write_text(text)
        with pytest.raises(LibraryError):
            PolicyLibrary(lib).get(EntryKey(TASK, FAILURE, "M4", 0))
