"""Training curves read back from the library's TensorBoard logs (tiny budgets)."""

import math
import subprocess
import sys

import pytest
from hypothesis import given
from hypothesis import strategies as st
from train_helpers import TINY_PPO

from recospec.errors import UsageError
from recospec.train import curves
from recospec.train.config import TrainConfig
from recospec.train.library import PolicyLibrary
from recospec.train.trainer import train

TASK = "soda_can_disposal"


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    root = tmp_path_factory.mktemp("lib")
    for variant in ("M3", "M4"):
        train(TrainConfig(task=TASK, failure="fallen_can_on_table", variant=variant, steps=96,
                          seed=0, library=str(root), checkpoint_every=96, episode_steps=16,
                          progress=False, overrides=dict(TINY_PPO)),
              base="train_helpers:make_hover")
    return root


def test_every_entry_gives_a_curve_per_tag(library):
    points, missing = curves.collect(PolicyLibrary(library), TASK, bin_steps=32)
    assert missing == []
    groups = {(p.variant, p.tag) for p in points}
    assert groups == {(v, t) for v in ("M3", "M4") for t in curves.TAGS}
    assert all(p.step % 32 == 0 and p.seeds == 1 and p.sd == 0 for p in points)
    success = [p.mean for p in points if p.tag == "episode/success"]
    assert all(0 <= m <= 1 for m in success)


def test_final_means_and_outputs(library, tmp_path):
    points, _ = curves.collect(PolicyLibrary(library), TASK, bin_steps=32)
    finals = curves.final_means(points)
    assert len(finals) == 2 * len(curves.TAGS)
    table = curves.markdown(finals)
    assert table.splitlines()[0].startswith("| Failure | Variant |") and "| M4 | ppo | 1 |" in table
    curves.write_csv(points, tmp_path / "c.csv")
    curves.plot(points, tmp_path / "c.png")
    assert (tmp_path / "c.csv").read_text().count("\n") == len(points) + 1
    assert (tmp_path / "c.png").stat().st_size > 1000


def test_a_task_without_entries_is_our_error(tmp_path):
    with pytest.raises(UsageError, match="found none"):
        curves.collect(PolicyLibrary(tmp_path), TASK)
    cli = subprocess.run([sys.executable, "-m", "recospec", "library", "curves", "--task", TASK,
                          "--library", str(tmp_path), "--out", str(tmp_path)],
                         check=False, capture_output=True, text=True)
    assert cli.returncode == 1 and "found none" in cli.stderr and "Traceback" not in cli.stderr


def test_the_command_writes_csv_markdown_and_png(library, tmp_path):
    cli = subprocess.run([sys.executable, "-m", "recospec", "library", "curves", "--task", TASK,
                          "--library", str(library), "--out", str(tmp_path), "--bin", "32"],
                         check=False, capture_output=True, text=True)
    assert cli.returncode == 0, cli.stderr
    assert {p.suffix for p in tmp_path.iterdir()} == {".csv", ".md", ".png"}


@given(st.lists(st.tuples(st.integers(0, 10_000), st.floats(-5, 5)), max_size=60),
       st.integers(1, 2_000))
def test_bins_average_exactly_the_points_inside_them(points, size):
    bins = curves.binned(points, size)
    for end, mean in bins.items():
        inside = [v for s, v in points if max(1, math.ceil(s / size)) * size == end]
        assert end % size == 0 and inside
        assert mean == pytest.approx(sum(inside) / len(inside))
    assert sum(1 for _ in bins) == len({max(1, math.ceil(s / size)) for s, _ in points})
