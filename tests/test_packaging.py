"""The wheel carries the grammar and the shipped specs, and an installed copy finds them.

The test copies the sources to a temporary directory (so the build leaves no ``build/`` or
``*.egg-info`` in the checkout), builds a wheel with the setuptools already installed, installs
it into a throwaway target directory and, from a subprocess whose working directory is outside
the source tree and whose path puts the installed copy first, parses a spec that imports
``stdlib.reco`` and runs ``recospec fmt --check`` on it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

pytest.importorskip("setuptools")

ROOT = Path(__file__).resolve().parent.parent

SPEC = """\
import "stdlib.reco"

task packaged {
  instruction "Touch the cube."
  components dist

  entity gripper: gripper
  entity cube: object
}
"""

PROBE = """\
import json, sys
import recospec
from recospec.cli import main
from recospec.lang.loader import load, shipped_specs_dir
from recospec.lang.parser import grammar_path

result = load(sys.argv[1])
print(json.dumps({
    "package": recospec.__file__,
    "grammar": str(grammar_path()),
    "specs": str(shipped_specs_dir()),
    "modules": [m.path for m in result.spec.modules] if result.spec else None,
    "codes": [d.code for d in result.diagnostics],
    "fmt": main(["fmt", "--check", sys.argv[1]]),
}))
"""


def _pip(*args: str, cwd: Path) -> None:
    subprocess.run(
        [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q", *args],
        cwd=cwd,
        check=True,
        timeout=300,
    )


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("packaging")
    src = tmp / "src"
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name if src.exists() else _mkdir(src) / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in ("recospec", "grammar", "specs"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    wheels = tmp / "wheels"
    _pip("wheel", "--no-deps", "--no-build-isolation", "--no-index", "-w", str(wheels), str(src),
         cwd=tmp)
    [wheel] = wheels.glob("recospec-*.whl")
    site = tmp / "site"
    _pip("install", "--no-deps", "--no-index", "--target", str(site), str(wheel), cwd=tmp)
    return tmp, wheel, site


def _mkdir(path: Path) -> Path:
    path.mkdir(parents=True)
    return path


def test_wheel_contains_grammar_specs_and_commands(installed):
    _, wheel, _ = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    for needed in ("recospec/grammar/reco.lark", "recospec/specs/stdlib.reco",
                   "recospec/cli/commands/fmt.py", "recospec/lang/fmt/printer.py"):
        assert needed in names, needed


@pytest.fixture(scope="module")
def probe(installed):
    """What the installed copy reports, run from outside the source tree."""
    tmp, _, site = installed
    work = _mkdir(tmp / "elsewhere")
    spec = work / "packaged.reco"
    spec.write_text(SPEC, encoding="utf-8")
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = str(site)
    # -P: no script directory or cwd on the path; -s: no user site. PYTHONPATH comes before
    # site-packages, where the editable install of the checkout lives.
    proc = subprocess.run(
        [sys.executable, "-P", "-s", "-c", PROBE, str(spec)],
        check=False,
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1]), site.resolve()


def test_installed_copy_is_the_one_imported(probe):
    report, site = probe
    assert Path(report["package"]).resolve().is_relative_to(site)
    assert report["fmt"] == 0


def test_installed_copy_finds_its_grammar(probe):
    report, site = probe
    assert Path(report["grammar"]).resolve() == site / "recospec" / "grammar" / "reco.lark"
    assert not any(code.startswith("syntax") for code in report["codes"])


def test_installed_copy_finds_its_stdlib(probe):
    report, site = probe
    assert Path(report["specs"]).resolve() == site / "recospec" / "specs"
    assert "import-not-found" not in report["codes"]
    stdlib = [Path(p).resolve() for p in report["modules"] if p.endswith("stdlib.reco")]
    assert stdlib == [site / "recospec" / "specs" / "stdlib.reco"]
