"""docs/vla.md's server files are real: the LIBERO-style one loads, the DROID one is refused
with exactly the error the page prints."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from recospec.vla.config import load
from recospec.vla.errors import VLAConfigError

DOC = Path(__file__).resolve().parents[2] / "docs" / "vla.md"


def blocks(lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```$", DOC.read_text(encoding="utf-8"),
                      re.DOTALL | re.MULTILINE)


def test_the_libero_style_file_loads_and_the_droid_file_is_refused_as_printed(tmp_path):
    libero, droid = blocks("toml")
    path = tmp_path / "libero.toml"
    path.write_text(libero, encoding="utf-8")
    cfg = load(str(path))
    assert cfg.action.dims == 7 and cfg.action.gripper_scale == -0.2 and cfg.chunk.execute == 5
    path.write_text(droid, encoding="utf-8")
    with pytest.raises(VLAConfigError) as caught:
        load(str(path))
    printed = [b for b in blocks("") if b.startswith("recospec: error:")]
    assert printed == [f"recospec: error: {caught.value}\n"]
