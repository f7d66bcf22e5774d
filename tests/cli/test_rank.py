"""``recospec rank`` on the command line: exit 0 ranks, 1 does not, 2 bad usage; JSON output."""

from __future__ import annotations

import json

import numpy as np
import pytest

from recospec.cli import main

BIN = (1.22, 1.34, 0.0)


def state(gripper, can, held=0.0):
    pos = {"gripper": list(gripper), "trash_can": list(BIN), "can_1": list(can),
           "can_2": [1.3, 0.8, 0.46], "can_3": [1.4, 0.7, 0.46]}
    return {"pos": pos, "grasp": {"gripper": {"can_1": held, "can_2": 0.0, "can_3": 0.0}}}


START = state((1.2, 0.6, 0.55), (1.2, 0.6, 0.433))
HELD = state((1.2, 0.6, 0.45), (1.2, 0.6, 0.433), held=1.0)
OVER = state((1.22, 1.34, 0.45), (1.22, 1.34, 0.435), held=1.0)
PLACED = state((1.22, 1.34, 0.45), (1.22, 1.34, 0.07))


def write(path, states, recovering, behaviour):
    lines = [json.dumps({"meta": {"recovering": recovering, "behaviour": behaviour}})]
    lines += [json.dumps(s) for s in states]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def traces(tmp_path):
    d = tmp_path / "traces"
    d.mkdir()
    write(d / "recovery.jsonl", [START, HELD, OVER, PLACED], True, "recovery")
    write(d / "hold.jsonl", [START, HELD, HELD, HELD], False, "grasp_hold")
    return d


def test_m4_ranks_exit_0_and_m3_required_exits_1(traces, capsys):
    args = ["rank", str(traces), "--task", "soda_can_disposal", "--failure", "fallen_can_on_table"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "M4: ranks the recovery first" in out and "grasp_hold" in out
    assert main([*args, "--require", "M3", "M4"]) == 1


def test_json_report(traces, capsys):
    assert main(["rank", str(traces), "--task", "soda_can_disposal", "--failure",
                 "fallen_can_on_table", "--json", "--variant", "M3", "M4"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report["variants"]) == {"M3", "M4"} and report["penalties"] is True
    assert [t["recovering"] for t in report["trajectories"]] == [False, True]  # name order


def test_npz_traces_with_meta(tmp_path, capsys):
    arrays = {f"pos/{k}": np.array([s["pos"][k] for s in (START, HELD, OVER, PLACED)])
              for k in START["pos"]}
    for k in START["grasp"]["gripper"]:
        arrays[f"grasp/gripper/{k}"] = np.array([s["grasp"]["gripper"][k]
                                                 for s in (START, HELD, OVER, PLACED)])
    arrays["meta"] = np.array(json.dumps({"recovering": True, "behaviour": "recovery"}))
    np.savez_compressed(tmp_path / "r.npz", **arrays)
    write(tmp_path / "h.jsonl", [START, HELD, HELD, HELD], False, "grasp_hold")
    assert main(["rank", str(tmp_path / "r.npz"), str(tmp_path / "h.jsonl"), "--task",
                 "soda_can_disposal", "--failure", "fallen_can_on_table"]) == 0


@pytest.mark.parametrize("extra", [
    [],                                                     # no descriptor, no task
    ["--task", "soda_can_disposal"],                        # no failure
    ["--task", "soda_can_disposal", "--failure", "nope"],   # unknown failure
    ["--task", "soda_can_disposal", "--failure", "fallen_can_on_table", "--gamma", "nan"],
    ["--task", "soda_can_disposal", "--failure", "fallen_can_on_table", "--require", "M2",
     "--variant", "M4"],
])
def test_bad_usage_exits_2(traces, extra, capsys):
    assert main(["rank", str(traces), *extra]) == 2
    assert "recospec: error:" in capsys.readouterr().err


def test_a_trace_without_a_label_is_bad_usage(tmp_path, capsys):
    (tmp_path / "t.jsonl").write_text("\n".join(json.dumps(s) for s in (START, HELD)) + "\n")
    assert main(["rank", str(tmp_path / "t.jsonl"), "--task", "soda_can_disposal",
                 "--failure", "fallen_can_on_table"]) == 2
    assert "meta" in capsys.readouterr().err


def test_no_traces_is_bad_usage(tmp_path, capsys):
    assert main(["rank", str(tmp_path), "--task", "soda_can_disposal",
                 "--failure", "fallen_can_on_table"]) == 2


def _npz(tmp_path, name: str, **extra) -> object:
    arrays = {f"pos/{k}": np.array([s["pos"][k] for s in (START, HELD)]) for k in START["pos"]}
    arrays.update(extra)
    path = tmp_path / name
    np.savez_compressed(path, **arrays)
    return path


def _rank_error(path, capsys) -> str:
    assert main(["rank", str(path), "--task", "soda_can_disposal",
                 "--failure", "fallen_can_on_table"]) == 2
    return capsys.readouterr().err


@pytest.mark.parametrize("extra, words", [
    ({"contact/gripper": np.array([0.0, 1.0])}, "contact.gripper as an object"),
    ({"angle/a/b": np.array([0.0, 1.0])}, "a number for angle.a"),
    ({"grasp/gripper": np.array([0.0, 1.0])}, "grasp.gripper as an object"),
])
def test_npz_states_are_checked_as_strictly_as_json_lines(tmp_path, capsys, extra, words):
    assert words in _rank_error(_npz(tmp_path, "x.npz", **extra), capsys)


def _rewrite_member(path, edit) -> None:
    """Rewrite the first member's local header and data in place (as a corrupt file would be)."""
    import zipfile

    with zipfile.ZipFile(path) as archive:
        info = archive.infolist()[0]
    data = bytearray(path.read_bytes())
    edit(data, info.header_offset)
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("kind, words", [
    ("encrypted", "encrypted"), ("method", "compression method"), ("deflate", "decompressing"),
])
def test_a_corrupt_npz_member_is_our_error(tmp_path, capsys, kind, words):
    path = _npz(tmp_path, "c.npz")

    def edit(data, offset):
        import struct

        name_len, extra_len = struct.unpack_from("<HH", data, offset + 26)
        start = offset + 30 + name_len + extra_len  # the member's data
        central = data.index(b"PK\x01\x02")  # its entry in the central directory
        if kind == "encrypted":  # the flag bit, in both headers
            data[offset + 6] |= 1
            data[central + 8] |= 1
        elif kind == "method":
            struct.pack_into("<H", data, central + 10, 99)
            struct.pack_into("<H", data, offset + 8, 99)
        else:
            data[start:start + 8] = b"\xff" * 8  # garbage where the deflate stream starts

    _rewrite_member(path, edit)
    err = _rank_error(path, capsys)
    assert words in err and "Traceback" not in err
