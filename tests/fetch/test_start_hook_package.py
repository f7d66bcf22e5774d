"""A start-state hook from a real installed package: built and installed with pip into a
folder, found through its entry point (group ``recospec.start_states``) by a fresh process that
resets the Fetch env into a failure declared with ``start { hook "NAME" }`` in a spec alone.

Nothing here is monkeypatched: the distribution's metadata is what ``importlib.metadata`` reads.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium")

ROOT = Path(__file__).resolve().parents[2]
HOOK_NAME = "can_on_the_table_again"

PYPROJECT = textwrap.dedent("""\
    [build-system]
    requires = ["setuptools>=61"]
    build-backend = "setuptools.build_meta"

    [project]
    name = "recospec-test-starts"
    version = "0.1.0"

    [project.entry-points."recospec.start_states"]
    can_on_the_table_again = "recospec_test_starts:can_on_the_table_again"
    """)

# The hook reuses a built-in initializer (the fallen can) and marks its plan, so the reset's
# info shows that this function, and no other, made the start state.
MODULE = textwrap.dedent("""\
    from recospec.fetch.failures import FAILURES

    def can_on_the_table_again(task_def, rng, start):
        plan = FAILURES["soda_can_disposal"]["fallen_can_on_table"](task_def, rng)
        plan.info = {**plan.info, "made_by": "recospec_test_starts", "hook": start.hook}
        return plan
    """)

RESET = textwrap.dedent("""\
    import json, sys
    import gymnasium as gym
    import recospec.fetch  # registers the envs
    from recospec.lang.loader import load_spec
    env = gym.make("recospec/SodaCanDisposal-v0", reco_spec=load_spec(sys.argv[1]),
                   max_episode_steps=5)
    _, info = env.reset(seed=0, options={"failure": "can_from_a_hook"})
    print(json.dumps({k: info[k] for k in ("failure", "made_by", "hook", "object")}))
    """)


def _spec(tmp_path: Path) -> Path:
    shipped = (ROOT / "specs" / "soda_can_disposal.reco").read_text(encoding="utf-8").rstrip()
    assert shipped.endswith("}")
    text = shipped[:-1] + (
        "  failure can_from_a_hook {\n    stages reach\n    role obj: object\n"
        f'    start {{ hook "{HOOK_NAME}" }}\n  }}\n}}\n')
    path = tmp_path / "soda_can_disposal.reco"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The package installed with pip into a folder of its own (a --target install)."""
    work = tmp_path_factory.mktemp("hookpkg")
    (work / "src").mkdir()
    (work / "src" / "pyproject.toml").write_text(PYPROJECT, encoding="utf-8")
    (work / "src" / "recospec_test_starts.py").write_text(MODULE, encoding="utf-8")
    site = work / "site"
    done = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
         "--no-build-isolation", "--target", str(site), str(work / "src")],
        capture_output=True, text=True, timeout=300)
    if done.returncode != 0 and "setuptools" in done.stderr and "No module named" in done.stderr:
        pytest.skip("setuptools is not installed: pip cannot build the test package offline")
    assert done.returncode == 0, done.stderr
    assert list(site.glob("recospec_test_starts-*.dist-info/entry_points.txt"))
    return site


def _run(site: Path | None, spec: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "osmesa"))
    paths = [str(site)] if site is not None else []
    env["PYTHONPATH"] = os.pathsep.join([*paths, str(ROOT), env.get("PYTHONPATH", "")])
    return subprocess.run([sys.executable, "-c", RESET, str(spec)], capture_output=True,
                          text=True, timeout=300, env=env)


def test_the_installed_hook_makes_the_start_state(installed, tmp_path):
    done = _run(installed, _spec(tmp_path))
    assert done.returncode == 0, done.stderr
    info = json.loads(done.stdout.strip().splitlines()[-1])
    assert info == {"failure": "can_from_a_hook", "made_by": "recospec_test_starts",
                    "hook": HOOK_NAME, "object": info["object"]}
    assert info["object"].startswith("can_")


def test_without_the_package_the_reset_names_the_group_and_what_is_installed(tmp_path):
    done = _run(None, _spec(tmp_path))
    assert done.returncode != 0
    assert f"expected an installed start-state hook {HOOK_NAME!r}" in done.stderr
    assert "recospec.start_states" in done.stderr and "UsageError" in done.stderr
