"""Class 5: every file recospec reads is a regular file of bounded size, read without hanging.

A FIFO anywhere a file is read (a spec, a ``-I`` folder's spec, a descriptor, a trace, a trigger
state, ``meta.json``, a server file, a frame) hung forever; ``/dev/zero`` was read until memory
ran out; a 2 MB ``.npz`` whose member declares 2 GiB allocated 2 GiB. Each case runs the real
command in a subprocess with a timeout: a hang fails the test. The last test reads the package's
own source to check that no module opens files for reading except through recospec.safeio.
"""

from __future__ import annotations

import ast
import io
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from security_helpers import TRACE, TRACE_DESC, cli_proc, one_error_line


@pytest.fixture
def fifo(tmp_path):
    def make(name: str) -> Path:
        path = tmp_path / name
        os.mkfifo(path)
        return path

    return make


def _cases(tmp: Path, special: Path) -> dict[str, list]:
    """Every place a file is read, with ``special`` (a FIFO or a device) in that place."""
    lib = tmp / "lib" / "soda_can_disposal" / "fallen_can_on_table" / "M4" / "seed-0"
    lib.mkdir(parents=True)
    if not (lib / "meta.json").exists():
        (lib / "meta.json").symlink_to(special)
    idir = tmp / "idir"
    idir.mkdir(exist_ok=True)
    if not (idir / "x.reco").exists():
        (idir / "x.reco").symlink_to(special)
    frames = tmp / "frames"
    frames.mkdir(exist_ok=True)
    if not (frames / "0.png").exists():
        (frames / "0.png").symlink_to(special)
    return {
        "lint spec": ["lint", special],
        "check --spec": ["check", "--spec", special, TRACE_DESC],
        "check descriptor": ["check", special],
        "check -I folder": ["check", "-I", idir, TRACE_DESC],
        "check --trigger": ["check", "--trigger", special, TRACE_DESC],
        "eval --trace": ["eval", "-d", TRACE_DESC, "-t", special],
        "eval --descriptor": ["eval", "-d", special, "-t", TRACE],
        "fmt": ["fmt", "--check", special],
        "library ls": ["library", "ls", "--library", tmp / "lib"],
        "library show": ["library", "show", "soda_can_disposal", "fallen_can_on_table", "M4", "0",
                         "--library", tmp / "lib"],
        "detect frames": ["detect", frames, "--task", "soda_can_disposal",
                          "--base-url", "http://127.0.0.1:9/v1"],
        "rank trace": ["rank", special, "-d", TRACE_DESC],
    }


CASE_NAMES = ["lint spec", "check --spec", "check descriptor", "check -I folder",
              "check --trigger", "eval --trace", "eval --descriptor", "fmt", "library ls",
              "library show", "detect frames", "rank trace"]


@pytest.mark.parametrize("case", CASE_NAMES)
@pytest.mark.parametrize("kind", ["fifo", "dev_zero", "directory"])
def test_no_special_file_hangs_or_exhausts_memory_anywhere(tmp_path, fifo, case, kind):
    if kind == "fifo":
        special = fifo("special.jsonl")
    elif kind == "dev_zero":
        special = Path("/dev/zero")
    else:
        special = tmp_path / "adir.reco"
        special.mkdir()
    argv = _cases(tmp_path, special)[case]
    # a hang fails with TimeoutExpired; /dev/zero without a bound runs out of memory (or time)
    done = cli_proc(*argv, timeout=60, env={"RECOSPEC_CACHE_DIR": str(tmp_path / "cache")})
    assert done.returncode in (0, 1, 2), done.stderr
    assert "Traceback" not in done.stderr, done.stderr


def _npz_bomb(path: Path, declared: int = 2 * 1024 ** 3) -> None:
    """A small .npz whose pos/gripper member declares ``declared`` bytes of float64 zeros."""
    n = declared // 8 // 3
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False,
                                                  "shape": (n, 3)})
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf, \
            zf.open("pos/gripper.npy", "w", force_zip64=True) as member:
        member.write(header.getvalue())
        chunk = bytes(1 << 24)
        for _ in range(declared // len(chunk)):
            member.write(chunk)


def test_an_npz_bomb_is_refused_before_allocation(tmp_path):
    bomb = tmp_path / "bomb.npz"
    _npz_bomb(bomb, declared=1024 ** 3)  # 1 GiB of zeros, about 1 MB on disk
    assert bomb.stat().st_size < 4 * 1024 ** 2
    # The CLI runs under a fresh parent that reports its only child's peak memory (this test
    # process's own RUSAGE_CHILDREN would include every earlier test's subprocesses).
    probe = ("import resource, subprocess, sys; "
             "done = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
             "sys.stderr.write(done.stderr); "
             "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); "
             "sys.exit(done.returncode)")
    done = subprocess.run([sys.executable, "-c", probe, sys.executable, "-m", "recospec", "eval",
                           "-d", str(TRACE_DESC), "-t", str(bomb)], capture_output=True,
                          text=True, timeout=120, check=False,
                          env={**os.environ, "RECOSPEC_CACHE_DIR": str(tmp_path / "cache")})
    assert done.returncode == 2, done.stderr
    line = one_error_line(done.stderr)
    assert "bomb.npz" in line and "bytes" in line
    peak_kib = int(done.stdout.strip().splitlines()[-1])  # far below the declared gigabyte
    assert peak_kib < 700 * 1024, peak_kib


def test_the_safe_reader_itself(tmp_path, fifo):
    from recospec import safeio

    f = tmp_path / "f.txt"
    f.write_bytes(b"x" * 10)
    assert safeio.read_bytes(f, limit=10) == b"x" * 10
    with pytest.raises(safeio.FileReadError, match="at most 9 bytes"):
        safeio.read_bytes(f, limit=9)
    with pytest.raises(safeio.FileReadError, match="a FIFO"):
        safeio.read_bytes(fifo("p"), limit=10)
    with pytest.raises(safeio.FileReadError, match="character device"):
        safeio.read_bytes("/dev/zero", limit=10)
    with pytest.raises(safeio.FileReadError, match="a directory"):
        safeio.read_bytes(tmp_path, limit=10)
    with pytest.raises(safeio.FileReadError, match="more"):  # /proc reports size 0
        safeio.read_bytes("/proc/self/status", limit=10)
    (tmp_path / "link").symlink_to(f)
    with pytest.raises(safeio.UntrustedFileError, match="symbolic link"):
        safeio.read_bytes(tmp_path / "link", limit=10, private=True)
    os.chmod(f, 0o666)
    with pytest.raises(safeio.UntrustedFileError, match="writable"):
        safeio.read_bytes(f, limit=10, private=True)


# Calls that read a file. Outside recospec/safeio.py each one must be listed here with why.
_READERS = {"read_text", "read_bytes", "load", "loadtxt", "fromfile", "ZipFile", "open",
            "fdopen", "load_replay_buffer"}
_ALLOWED = {
    # (module, call, line excerpt): why it is not a hostile read
    ("recospec/fetch/demo.py", "open"): "writes rewards.csv",
    ("recospec/train/lock.py", "fdopen"): "the lock file, opened O_NOFOLLOW for the pid (never parsed)",
    ("recospec/train/report.py", "open"): "writes CSV",
    ("recospec/train/curves.py", "open"): "writes CSV",
    ("recospec/cli/__init__.py", "open"): "opens /dev/null for writing",
    ("recospec/cli/commands/detector_eval.py", "open"): "writes detections.jsonl",
    ("recospec/cli/commands/fmt.py", "fdopen"): "writes the formatted file",
    ("recospec/vla/config.py", "fdopen"): "reads a descriptor safeio.open_regular checked",
    ("recospec/vlm/frames.py", "open"): "Image.open on bytes already read by safeio",
    ("recospec/vla/connection.py", "open"): "a WebSocket connection, not a file",
    ("recospec/vla/remote_base.py", "open"): "a WebSocket connection, not a file",
    ("recospec/vlm/client.py", "open"): "an HTTP request (urllib's opener), not a file",
    ("recospec/train/safe_models.py", "load"): "torch.load(weights_only=True) on bytes safeio read",
    ("recospec/train/safe_models.py", "ZipFile"): "a zip of bytes safeio read, members bounded",
}


def test_every_file_read_goes_through_safeio():
    import recospec

    package = Path(recospec.__file__).resolve().parent  # the code under test, wherever it is
    found = []
    for path in sorted(package.rglob("*.py")):
        rel = str(path.relative_to(package.parent))
        if rel.startswith("recospec/safeio/"):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.Call):
                continue
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
            owner = func.value if isinstance(func, ast.Attribute) else None
            owner_name = getattr(owner, "id", getattr(owner, "attr", "")) if owner else ""
            if name not in _READERS or owner_name in ("safeio", "os"):
                continue
            if name == "load" and owner_name not in ("np", "numpy", "json", "pickle", "torch",
                                                     "th", "cloudpickle", "VecNormalize") \
                    and not isinstance(owner, ast.Call):
                continue  # our own load(...) functions; SB3's Learner.load(...) is flagged
            if name == "open" and owner_name in ("self", "conn", "zf", "zipfile", "archive"):
                continue  # a connection, or a member of a zip already read through safeio
            if name == "load_replay_buffer" and owner is None:
                continue  # recospec.train.safe_resume's own, not SB3's pickle loader
            if (rel, name) not in _ALLOWED:
                found.append(f"{rel}:{node.lineno}: {owner_name + '.' if owner_name else ''}{name}()")
    assert found == [], "read files through recospec.safeio:\n" + "\n".join(found)
