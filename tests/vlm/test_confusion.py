"""The confusion matrix: counting, row normalization, the paper's metrics, CSV and PNG."""

from __future__ import annotations

import csv
import io
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from recospec.errors import UsageError
from recospec.vlm.confusion import NONE, ConfusionMatrix, Row, predicted_failure

ROWS = (Row("soda", "fallen"), Row("soda", "dropped"), Row("box", "lid"))


def test_rates_are_row_normalized_with_support():
    m = ConfusionMatrix(ROWS)
    for predicted in ["fallen"] * 9 + ["dropped"]:
        m.add("soda", "fallen", predicted)
    for predicted in ["dropped"] * 4 + [None]:
        m.add("soda", "dropped", predicted)
    assert m.columns == ("fallen", "dropped", "lid", NONE)
    assert m.rates()[0] == [0.9, 0.1, 0.0, 0.0]
    assert m.rates()[1] == [0.0, 0.8, 0.0, 0.2]
    assert m.rates()[2] == [0.0, 0.0, 0.0, 0.0]  # no support
    assert [m.support(i) for i in range(3)] == [10, 5, 0]


def test_paper_metrics():
    m = ConfusionMatrix(ROWS[:2])
    for predicted in ["fallen"] * 9 + ["dropped"]:
        m.add("soda", "fallen", predicted)
    for predicted in ["dropped"] * 8 + ["fallen"] * 2:
        m.add("soda", "dropped", predicted)
    s = m.summary()
    assert s["detections"] == 20 and s["correct"] == 17
    assert s["aggregate_accuracy"] == pytest.approx(0.85)
    assert s["macro_accuracy"] == pytest.approx(0.85)
    assert s["classwise_std"] == pytest.approx(0.05)
    assert m.summary("box")["aggregate_accuracy"] is None


def test_a_prediction_outside_the_task_is_none():
    m = ConfusionMatrix(ROWS)
    m.add("soda", "fallen", "lid")  # lid is the box task's failure, not soda's
    m.add("soda", "fallen", "made up")
    assert m.count(0, NONE) == 2
    with pytest.raises(UsageError):
        m.add("soda", "lid", "lid")


def test_shared_failure_names_are_told_apart():
    m = ConfusionMatrix((Row("a", "dropped"), Row("b", "dropped")))
    assert m.labels == ("a:dropped", "b:dropped")
    m.add("b", "dropped", "dropped")
    assert m.count(1, "b:dropped") == 1


def test_csv_rates_and_counts():
    m = ConfusionMatrix(ROWS[:2])
    m.add("soda", "fallen", "fallen")
    m.add("soda", "fallen", None)
    rows = list(csv.reader(io.StringIO(m.to_csv())))
    assert rows[0] == ["task", "true_failure", "fallen", "dropped", NONE, "support"]
    assert rows[1] == ["soda", "fallen", "0.5000", "0.0000", "0.5000", "2"]
    counts = list(csv.reader(io.StringIO(m.to_csv(normalized=False))))
    assert counts[1] == ["soda", "fallen", "1", "0", "1", "2"]


def test_png_is_written(tmp_path):
    from PIL import Image

    m = ConfusionMatrix(ROWS)
    m.add("soda", "fallen", "fallen")
    m.add("box", "lid", "lid")
    path = tmp_path / "confusion.png"
    m.write_png(path)
    with Image.open(path) as image:
        assert image.format == "PNG" and image.size[0] > 100


def test_predicted_failure_normalizes_aliases():
    from recospec.lang.specindex import spec_for

    task = spec_for("soda_can_disposal").tasks["soda_can_disposal"]
    assert predicted_failure(task, {"failure": "Fallen can"}) == "fallen_can_on_table"
    assert predicted_failure(task, {"failure": "rolled away"}) is None
    assert predicted_failure(task, {"failure": 3}) is None
    assert predicted_failure(task, None) is None


@given(st.lists(st.tuples(st.sampled_from(ROWS),
                          st.sampled_from(["fallen", "dropped", "lid", None])), max_size=40))
def test_every_supported_row_sums_to_one(adds):
    m = ConfusionMatrix(ROWS)
    for row, predicted in adds:
        m.add(row.task, row.failure, predicted)
    for i, rates in enumerate(m.rates()):
        assert math.isclose(sum(rates), 1.0) if m.support(i) else sum(rates) == 0
    assert sum(m.support(i) for i in range(len(ROWS))) == len(adds)
