"""Train -> library -> load -> evaluate, resume after a kill, fingerprint refusal (tiny budgets)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from train_helpers import TINY_PPO

import recospec
from recospec.errors import RecoError, UsageError
from recospec.train import checkpoint, evaluation, report
from recospec.train.actor import load_actor
from recospec.train.config import EntryKey, TrainConfig
from recospec.train.library import FingerprintMismatch, PolicyLibrary
from recospec.train.trainer import train

HERE = Path(__file__).parent
SPEC_FILE = Path("specs/soda_can_disposal.reco").resolve()
SPEC = recospec.load_spec(SPEC_FILE)
TASK, FAILURE = "soda_can_disposal", "fallen_can_on_table"
BASE = "train_helpers:make_hover"


def config(library, **kw):
    args = {"task": TASK, "failure": FAILURE, "variant": "M4", "steps": 64, "seed": 0,
            "library": str(library), "checkpoint_every": 32, "episode_steps": 20,
            "progress": False, "overrides": dict(TINY_PPO)}
    args.update(kw)
    return TrainConfig(**args)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    lib = tmp_path_factory.mktemp("lib")
    entry = train(config(lib), base=BASE)
    return lib, entry


def test_entry_metadata(trained):
    lib, entry = trained
    meta = json.loads((entry.path / "meta.json").read_text())
    assert meta["spec_fingerprint"] == recospec.compiler.spec_fingerprint(SPEC)
    assert meta["learner"] == "ppo" and meta["steps"] == 64
    assert meta["hyperparameters"]["n_steps"] == 32 and meta["hyperparameters"]["gamma"] == 0.99
    assert (entry.path / "model.zip").is_file() and (entry.path / "vecnormalize.json").is_file()
    assert not list(entry.path.glob("*.pkl"))  # nothing in an entry is a pickle
    assert any((entry.path / "tb").rglob("events.out.tfevents.*"))
    assert not (entry.path / "checkpoints").exists()
    assert [e.key for e in PolicyLibrary(lib).entries()] == [entry.key]


def test_round_trip_load_and_evaluate(trained):
    lib, entry = trained
    actor = load_actor(PolicyLibrary(lib), entry.key, SPEC)
    a = actor.act(np.zeros(8))
    assert a.shape == (4,) and np.all(np.abs(a) <= 1)
    job = evaluation.EvalJob(task=TASK, method="M4", seed=0, failures=(FAILURE,), trials=2,
                             library=str(lib), horizon=6, interval=3, threshold=0.5,
                             confusion=False, base=BASE, detector="train_helpers:make_oracle")
    m4 = evaluation.run_job(job)
    m1 = evaluation.run_job(evaluation.EvalJob(**{**job.__dict__, "method": "M1", "seed": None}))
    assert [r.active_steps for r in m4] == [6, 6] and [r.active_steps for r in m1] == [0, 0]
    assert all(r.detected == FAILURE and r.learner == "ppo" for r in m4)
    assert [r.env_seed for r in m4] == [r.env_seed for r in m1]  # paired scenes
    summaries = report.summarize(m1 + m4)
    pooled = {s.method: s for s in summaries if s.failure == "all"}
    assert pooled["M4"].trials == 2 and pooled["M1"].learner == "none"
    evaluation.record_in_library(m4, PolicyLibrary(lib), "smoke")
    assert PolicyLibrary(lib).get(entry.key).meta["evaluation"]["smoke"]["trials"] == 2


def test_existing_entry_is_not_overwritten(trained):
    lib, entry = trained
    with pytest.raises(UsageError, match="--resume"):
        train(config(lib), base=BASE)
    assert train(config(lib, resume=True), base=BASE).path == entry.path


def test_changed_spec_is_refused(trained, tmp_path):
    lib, entry = trained
    text = SPEC_FILE.read_text().replace("regularize paper", "regularize paper, lambda1 = 0.02")
    assert text != SPEC_FILE.read_text()
    changed = tmp_path / "soda_can_disposal.reco"
    changed.write_text(text)
    with pytest.raises(FingerprintMismatch, match="spec fingerprint"):
        load_actor(PolicyLibrary(lib), entry.key, recospec.load_spec(changed))


def test_changed_reward_is_refused(trained, tmp_path):
    _lib, entry = trained
    copy = PolicyLibrary(tmp_path)
    meta = {**entry.meta, "reward_fingerprint": "0" * 32}
    copy.write(entry.key, meta)
    with pytest.raises(FingerprintMismatch, match="reward fingerprint") as info:
        load_actor(copy, entry.key, SPEC)
    assert isinstance(info.value, RecoError)


def test_missing_entry_is_a_library_error(tmp_path):
    with pytest.raises(RecoError, match="expected a trained entry"):
        load_actor(PolicyLibrary(tmp_path), EntryKey(TASK, FAILURE, "M3", 9), SPEC)


KILLED_RUN = """
import sys
sys.path.insert(0, {here!r})
from train_helpers import TINY_PPO
from recospec.train.config import TrainConfig
from recospec.train.trainer import train
train(TrainConfig(task={task!r}, failure={failure!r}, variant="M3", steps=10**6, seed=1,
                  library={lib!r}, checkpoint_every=32, episode_steps=20, progress=False,
                  tensorboard=False, algo={algo!r}, overrides={overrides!r}), base={base!r})
"""
SAC_TINY = {"learning_starts": 20, "batch_size": 16, "buffer_size": 1000}


def wait_for_checkpoint(proc, folder, steps: int = 1, timeout: float = 120) -> None:
    """Until the training subprocess ``proc`` has a checkpoint of >= ``steps`` (or has ended)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        found = checkpoint.all_checkpoints(folder)
        if found and found[-1].steps >= steps:
            return
        time.sleep(0.2)


@pytest.mark.parametrize("algo", ["ppo", "sac"])  # SAC also restores its replay buffer and
def test_resume_after_sigkill_continues_from_the_last_checkpoint(tmp_path, algo):  # entropy
    lib = tmp_path / "lib"
    overrides = dict(TINY_PPO) if algo == "ppo" else SAC_TINY
    code = KILLED_RUN.format(here=str(HERE), task=TASK, failure=FAILURE, lib=str(lib), base=BASE,
                             algo=algo, overrides=overrides)
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=os.getcwd(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    folder = PolicyLibrary(lib).path(EntryKey(TASK, FAILURE, "M3", 1)) / "checkpoints"
    try:
        wait_for_checkpoint(proc, folder, steps=64)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    found = checkpoint.all_checkpoints(folder)
    assert found, f"no checkpoint written before the kill: {proc.stderr.read().decode()[-2000:]}"
    last = found[-1].steps
    assert len(found) <= checkpoint.KEEP
    entry = train(config(lib, variant="M3", seed=1, steps=last + 64, resume=True,
                         tensorboard=False, algo=algo, overrides=overrides), base=BASE)
    assert entry.meta["resumed_from"] == last
    assert entry.steps == last + 64 and entry.meta["learner"] == algo


def test_unfinished_run_needs_resume(tmp_path):
    lib = tmp_path / "lib"
    folder = PolicyLibrary(lib).path(EntryKey(TASK, FAILURE, "M4", 0)) / "checkpoints"
    (folder / "ckpt-0000000032").mkdir(parents=True)
    (folder / "ckpt-0000000032" / checkpoint.MARKER).write_text('{"steps": 32}')
    with pytest.raises(UsageError, match="--resume"):
        train(config(lib), base=BASE)
    assert PolicyLibrary(lib).in_progress() == [folder.parent]


def test_sac_entry_records_its_learner(tmp_path):
    entry = train(config(tmp_path, algo="sac", steps=40,
                         overrides={"learning_starts": 20, "batch_size": 16, "buffer_size": 1000},
                         tensorboard=False), base=BASE)
    assert entry.meta["learner"] == "sac" and entry.steps == 40
    assert load_actor(PolicyLibrary(tmp_path), entry.key, SPEC).act(np.zeros(8)).shape == (4,)


def test_paper_preset_trains_one_rollout_with_the_papers_network(tmp_path):
    """The paper's table: MLP (4096, 1024, 128) for actor and critic, n_steps 100, one env."""
    cfg = config(tmp_path, preset="paper", steps=100, checkpoint_every=100, overrides={})
    entry = train(cfg, base=BASE)
    meta = json.loads((entry.path / "meta.json").read_text())
    hp = meta["hyperparameters"]
    assert (hp["n_steps"], hp["batch_size"], hp["n_envs"]) == (100, 100, 1)
    assert hp["net_arch"] == [4096, 1024, 128] and meta["preset"] == "paper"
    from stable_baselines3 import PPO

    model = PPO.load(entry.path / "model.zip", device="cpu")
    widths = [m.out_features for m in model.policy.mlp_extractor.policy_net if hasattr(m, "out_features")]
    assert widths == [4096, 1024, 128]


def test_a_library_that_is_a_file_is_our_error(tmp_path):
    not_a_folder = tmp_path / "library"
    not_a_folder.write_text("not a folder")
    with pytest.raises(RecoError, match="expected a writable library folder"):
        train(config(not_a_folder), base=BASE)
    assert not_a_folder.read_text() == "not a folder"


def test_ctrl_c_in_the_cli_says_how_to_resume_and_resume_finishes(tmp_path):
    lib = tmp_path / "lib"
    cmd = [sys.executable, "-m", "recospec", "train", "--task", TASK, "--failure", FAILURE,
           "--variant", "M4", "--seed", "2", "--steps", str(10**6), "--checkpoint-every", "32",
           "--episode-steps", "20", "--library", str(lib), "--base", BASE, "--no-tensorboard",
           *[x for kv in TINY_PPO.items() for x in ("--set", f"{kv[0]}={kv[1]}")]]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    # SIGINT handled as in a terminal, even when the tests run as a background job (which
    # starts with it ignored, an ignore the trainer keeps: recospec/train/interrupt.py)
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    folder = PolicyLibrary(lib).path(EntryKey(TASK, FAILURE, "M4", 2)) / "checkpoints"
    try:
        wait_for_checkpoint(proc, folder)
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    err = err.decode()
    assert proc.returncode == 130, err[-2000:]
    assert "--resume" in err and "Traceback" not in err
    last = checkpoint.all_checkpoints(folder)[-1].steps
    cmd[cmd.index("--steps") + 1] = str(last + 32)
    done = subprocess.run([*cmd, "--resume"], env=env, check=False, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    assert PolicyLibrary(lib).get(EntryKey(TASK, FAILURE, "M4", 2)).meta["resumed_from"] == last


def test_resume_refuses_a_checkpoint_made_for_another_run(tmp_path):
    from recospec.train.trainer import check_resumable

    recorded = {"reward_fingerprint": "aaa", "algo": "ppo", "residual_scales": {"gripper": 2.0}}
    now = {"reward_fingerprint": "bbb", "algo": "ppo", "residual_scales": {"gripper": 0.5}}
    with pytest.raises(UsageError, match="reward_fingerprint: checkpoint \"aaa\", now \"bbb\"") as info:
        check_resumable(recorded, now, tmp_path)
    assert "residual_scales" in str(info.value) and "algo" not in str(info.value)
    check_resumable(None, now, tmp_path)  # checkpoints older than the record resume as before
    check_resumable(dict(now), now, tmp_path)


def test_resume_with_another_learner_is_refused_before_training(tmp_path):
    lib = tmp_path / "lib"
    folder = PolicyLibrary(lib).path(EntryKey(TASK, FAILURE, "M4", 0)) / "checkpoints"
    code = KILLED_RUN.format(here=str(HERE), task=TASK, failure=FAILURE, lib=str(lib), base=BASE,
                             algo="ppo", overrides=dict(TINY_PPO))
    code = code.replace('variant="M3", steps=10**6, seed=1', 'variant="M4", steps=10**6, seed=0')
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        wait_for_checkpoint(proc, folder)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert checkpoint.all_checkpoints(folder)
    with pytest.raises(UsageError, match="algo: checkpoint \"ppo\", now \"sac\""):
        train(config(lib, algo="sac", steps=10**6, resume=True, tensorboard=False,
                     overrides={"learning_starts": 20}), base=BASE)


def test_bad_hyperparameter_values_are_usage_errors_before_any_folder(tmp_path):
    for bad in ({"n_envs": 0}, {"net_arch": 5}, {"n_steps": 1}, {"gamma": float("nan")},
                {"batch_size": "x"}):
        with pytest.raises(UsageError, match="expected"):
            config(tmp_path / "lib", overrides=bad)
    assert not (tmp_path / "lib").exists()


def test_the_same_entry_twice_in_one_call_is_refused():
    from recospec.train.parallel import train_many

    with pytest.raises(UsageError, match="expected each library entry once"):
        train_many([config("lib"), config("lib")])


def test_a_corrupt_model_is_a_library_error(trained, tmp_path):
    import shutil

    lib, entry = trained
    copy = tmp_path / "lib"
    shutil.copytree(lib, copy)
    (PolicyLibrary(copy).path(entry.key) / "model.zip").write_bytes(b"not a zip")
    with pytest.raises(RecoError, match="expected a readable model.zip"):
        load_actor(PolicyLibrary(copy), entry.key, SPEC)


def test_a_corrupt_checkpoint_is_our_error_on_resume(tmp_path):
    lib = tmp_path / "lib"
    folder = PolicyLibrary(lib).path(EntryKey(TASK, FAILURE, "M4", 0)) / "checkpoints"
    ckpt = folder / "ckpt-0000000032"
    ckpt.mkdir(parents=True)
    (ckpt / "model.zip").write_bytes(b"not a zip")
    (ckpt / checkpoint.MARKER).write_text('{"steps": 32}')
    with pytest.raises(RecoError, match="expected a readable checkpoint in .*ckpt-0000000032"):
        train(config(lib, resume=True, tensorboard=False), base=BASE)


def test_hyperparameters_too_large_for_a_float_are_usage_errors(tmp_path):
    for bad in ({"n_steps": 10 ** 400}, {"batch_size": 10 ** 5000}, {"gamma": 10 ** 400}):
        with pytest.raises(UsageError, match="expected"):
            config(tmp_path / "lib", overrides=bad)
