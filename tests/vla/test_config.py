"""``--base openpi://HOST:PORT`` and server files: every key checked, nothing read unsafely."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from recospec.vla.config import SCENE, is_remote, load
from recospec.vla.errors import VLAConfigError

LIBERO = """\
url = "ws://gpu-box:8000"
api_key_env = "OPENPI_API_KEY"
request_timeout_s = 2

[observation]
images = { "observation/image" = "scene", "observation/wrist_image" = "gripper_camera_rgb" }
state = "proprio"
state_size = 8
recospec_keys = false

[chunk]
execute = 5

[action]
dims = 7
position_scale = 20
gripper = 6
gripper_scale = -0.2
"""


def write(tmp_path, text, name="server.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def test_openpi_url_defaults_to_fetchs_own_action_space():
    cfg = load("openpi://127.0.0.1:8000")
    assert cfg.url == "ws://127.0.0.1:8000" and cfg.source == "openpi://127.0.0.1:8000"
    assert cfg.action.dims == 4 and cfg.action.gripper == 3
    assert dict(cfg.observation.images)["observation/image"] == SCENE
    assert cfg.chunk.pipeline and cfg.observation.recospec_keys


def test_a_libero_style_server_file(tmp_path):
    cfg = load(write(tmp_path, LIBERO))
    assert cfg.request_timeout_s == 2.0 and cfg.api_key_env == "OPENPI_API_KEY"
    assert cfg.observation.state == "proprio" and cfg.observation.state_size == 8
    assert cfg.chunk.execute == 5 and cfg.action.position_scale == (20.0, 20.0, 20.0)


@pytest.mark.parametrize("target", ["openpi://", "openpi://host", "openpi://host:port",
                                    "openpi://host:8000/path", "openpi://u:p@host:8000",
                                    "openpi://host:99999", "openpi://host:8000?x=1"])
def test_bad_urls_are_config_errors(target):
    with pytest.raises(VLAConfigError):
        load(target)


@pytest.mark.parametrize(("text", "match"), [
    ("", "ws://"),
    ('url = "http://h:1"', "ws://"),
    ('url = "ws://user:pw@h:1"', "without credentials"),
    ('url = "ws://h:1"\nurl2 = 1', "url2"),
    ('url = "ws://h:1"\n[observation]\nstate = "joints"', "in range"),
    ('url = "ws://h:1"\n[observation]\nimages = { k = "no_such_camera" }\nstate_size = 0',
     "in range"),
    ('url = "ws://h:1"\n[observation]\nimage_size = [224]', "height, width"),
    ('url = "ws://h:1"\nrequest_timeout_s = nan', "finite"),
    ('url = "ws://h:1"\nrequest_timeout_s = inf', "finite"),
    ('url = "ws://h:1"\nrequest_timeout_s = -1', "in range"),
    ('url = "ws://h:1"\nconnect_timeout_s = "10"', "type float"),
    ('url = "ws://h:1"\nmax_message_mib = 1e400', "finite"),
    ('url = "ws://h:1"\n[chunk]\nexecute = true', "type int"),
    ('url = "ws://h:1"\n[chunk]\nlead = 100000000000000000000', "in range"),
    ('url = "ws://h:1"\n[action]\nspace = "joint_velocity"\ndims = 8\ngripper = 7', "refused"),
    ('url = "ws://h:1"\n[action]\ndims = 7\ngripper = 7', "distinct"),
    ('url = "ws://h:1"\n[latent]\nkey = ""', "in range"),
    ('url = "ws://h:1"\napi_key_env = "A B"', "in range"),
    ("url = [", "TOML"),
    ("x = " + "[" * 30_000, "TOML|too deep"),  # tomllib recursed past Python's limit
])
def test_bad_server_files_are_config_errors(tmp_path, text, match):
    with pytest.raises(VLAConfigError, match=match):
        load(write(tmp_path, text))


def test_missing_oversized_and_special_files_are_refused_without_blocking(tmp_path):
    with pytest.raises(VLAConfigError, match="readable"):
        load(str(tmp_path / "none.toml"))
    with pytest.raises(VLAConfigError, match="at most"):
        load(write(tmp_path, "# x\n" * 20_000))
    with pytest.raises(VLAConfigError, match="regular"):
        load(str(tmp_path))
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)  # nobody writes it: reading it naively would block forever
    with pytest.raises(VLAConfigError, match="regular"):
        load(str(fifo))


def test_is_remote_tells_servers_from_factories():
    assert is_remote("openpi://h:1") and is_remote("servers/pi05.toml")
    assert not is_remote("recospec.train.trainer:scripted_base") and not is_remote(None)


def test_import_recospec_and_the_config_import_nothing_heavy():
    code = ("import sys, recospec, recospec.vla.config, recospec.vla.codec; "
            "print(sorted(m for m in ('websockets', 'msgpack', 'torch', 'mujoco', 'gymnasium') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
