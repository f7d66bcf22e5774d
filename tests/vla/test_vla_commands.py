"""``--base openpi://HOST:PORT`` on the command line: the scripted policy behind a loopback
openpi-protocol server trains a library entry, is evaluated, demoed and baselined."""

from __future__ import annotations

import json

import pytest

for module in ("mujoco", "gymnasium", "torch", "stable_baselines3"):
    pytest.importorskip(module)

from vla_servers import closed_port

from recospec.cli import main
from recospec.vla.scripted_server import serve

TASK, FAILURE = "soda_can_disposal", "can_held_not_released"


@pytest.fixture(scope="module")
def server():
    server = serve(chunk=8)
    yield server
    server.stop()


def test_train_then_evaluate_behind_the_served_base(server, tmp_path, capsys):
    base = f"openpi://127.0.0.1:{server.port}"
    lib, out = tmp_path / "lib", tmp_path / "out"
    code = main(["train", "--task", TASK, "--failure", FAILURE, "--variant", "M4", "--steps", "64",
                 "--episode-steps", "16", "--library", str(lib), "--base", base,
                 "--no-tensorboard", "--checkpoint-every", "32", "--set", "n_envs=1",
                 "--set", "n_steps=32", "--set", "batch_size=32", "--set", "n_epochs=1"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert f"trained {TASK}/{FAILURE}/M4/seed 0" in captured.out
    assert "recospec: openpi base ws://127.0.0.1:" in captured.err  # the round-trip report
    meta = json.loads((lib / TASK / FAILURE / "M4" / "seed-0" / "meta.json").read_text())
    assert meta["base_policy"] == base
    [timing] = meta["base_timing"]
    assert timing["requests"] > 0 and timing["rtt_ms_median"] > 0 and timing["steps"] >= 64

    code = main(["evaluate", "--task", TASK, "--failure", FAILURE, "--method", "M1", "M4",
                 "--trials", "2", "--horizon", "12", "--workers", "1", "--library", str(lib),
                 "--out", str(out), "--base", base])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert (out / f"{TASK}.csv").is_file() and "| M4 |" in captured.out
    assert captured.err.count("round trip median") == 2  # one base per method
    assert "evaluation" in json.loads((lib / TASK / FAILURE / "M4" / "seed-0" / "meta.json")
                                      .read_text())


def test_an_entry_trained_behind_the_scripted_base_is_refused_behind_a_server(server, tmp_path,
                                                                             capsys):
    lib = tmp_path / "lib"
    assert main(["train", "--task", TASK, "--failure", FAILURE, "--variant", "M4", "--steps",
                 "32", "--episode-steps", "16", "--library", str(lib), "--no-tensorboard",
                 "--set", "n_envs=1", "--set", "n_steps=32", "--set", "batch_size=32",
                 "--set", "n_epochs=1"]) == 0
    code = main(["evaluate", "--task", TASK, "--failure", FAILURE, "--method", "M4",
                 "--trials", "1", "--horizon", "4", "--workers", "1", "--library", str(lib),
                 "--out", str(tmp_path / "out"), "--base", f"openpi://127.0.0.1:{server.port}"])
    assert code == 2 and "trained behind the base policy evaluated" in capsys.readouterr().err


def test_demo_and_baseline_with_the_served_base(server, tmp_path, capsys):
    base = f"openpi://127.0.0.1:{server.port}"
    code = main(["demo", "--task", TASK, "--failure", FAILURE, "--steps", "12", "--frames", "2",
                 "--out", str(tmp_path / "demo"), "--base", base])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "base: 12 steps" in captured.out and (tmp_path / "demo" / "frames.png").is_file()

    # a server file this time, and no images: the baseline runs the whole 300-step episode
    blind = _server_file(tmp_path, f'url = "ws://127.0.0.1:{server.port}"\n'
                                   "[observation]\nimages = {}\n")
    code = main(["baseline", "--task", TASK, "--trials", "1", "--json", "--base", blind])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    [row] = json.loads(captured.out)
    assert row["trials"] == 1 and row["steps"] == 300 and row["injection_known"] is False


def _server_file(tmp_path, text):
    path = tmp_path / "server.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


@pytest.mark.parametrize(("argv", "message"), [
    (["train", "--task", TASK, "--failure", FAILURE, "--steps", "8"], "refused"),
    (["evaluate", "--task", TASK, "--failure", FAILURE, "--method", "M1"], "refused"),
    (["baseline", "--task", TASK, "--trials", "1"], "refused"),
    (["demo", "--task", TASK, "--failure", FAILURE, "--steps", "2"], "refused"),
])
def test_a_joint_space_server_is_refused_before_anything_runs(tmp_path, capsys, argv, message):
    path = _server_file(tmp_path, 'url = "ws://127.0.0.1:1"\n[action]\nspace = "joint_velocity"\n'
                                  "dims = 8\ngripper = 7\n")
    code = main([*argv, "--base", path, *(["--library", str(tmp_path / "lib")]
                                          if argv[0] in ("train", "evaluate") else []),
                 *(["--out", str(tmp_path / "o")] if argv[0] in ("evaluate", "demo") else [])])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err
    assert not (tmp_path / "lib").exists()


def test_no_server_is_one_line_and_exit_2(tmp_path, capsys):
    path = _server_file(tmp_path, f'url = "ws://127.0.0.1:{closed_port()}"\n'
                                  "connect_timeout_s = 0.3\n")
    code = main(["evaluate", "--task", TASK, "--failure", FAILURE, "--method", "M1",
                 "--trials", "1", "--horizon", "2", "--workers", "1",
                 "--out", str(tmp_path / "o"), "--base", path])
    err = capsys.readouterr().err
    assert code == 2 and "expected a policy server at ws://127.0.0.1:" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_flags_that_do_not_go_with_a_served_base(server, capsys):
    base = f"openpi://127.0.0.1:{server.port}"
    assert main(["baseline", "--task", TASK, "--no-injection", "--base", base]) == 2
    assert "--inject" in capsys.readouterr().err
    assert main(["demo", "--task", TASK, "--policy", "recovery", "--base", base]) == 2
    assert "--policy base" in capsys.readouterr().err
