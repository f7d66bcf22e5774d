"""One writer per library entry: a second trainer is refused, a dead holder leaves no lock."""

import subprocess
import sys
import time

import pytest

from recospec.train import lock


def test_a_held_entry_is_refused_and_free_again_after(tmp_path):
    with lock.hold(tmp_path, "entry X"):
        assert lock.busy(tmp_path)
        with (pytest.raises(lock.EntryBusy, match="expected no other process using entry X"),
              lock.hold(tmp_path, "entry X")):
            pass
    assert not lock.busy(tmp_path)
    with lock.hold(tmp_path, "entry X"):  # free again
        pass


def test_a_killed_holder_leaves_no_stale_lock(tmp_path):
    code = ("import sys, time; from pathlib import Path; from recospec.train import lock\n"
            f"with lock.hold(Path({str(tmp_path)!r}), 'e'):\n"
            "    print('held', flush=True); time.sleep(60)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        assert lock.busy(tmp_path)
        with pytest.raises(lock.EntryBusy, match=f"pid {proc.pid}"), lock.hold(tmp_path, "e"):
            pass
    finally:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 10
    while lock.busy(tmp_path) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not lock.busy(tmp_path)


def test_a_lock_file_holding_garbage_names_no_pid_and_raises_ours(tmp_path):
    code = ("import sys, time; from pathlib import Path; from recospec.train import lock\n"
            f"with lock.hold(Path({str(tmp_path)!r}), 'e'):\n"
            f"    Path({str(tmp_path)!r}, lock.LOCK).write_bytes(b'\\xff' * 4096)\n"
            "    print('held', flush=True); time.sleep(60)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        with pytest.raises(lock.EntryBusy, match="pid unknown"), lock.hold(tmp_path, "e"):
            pass
    finally:
        proc.kill()
        proc.wait()
