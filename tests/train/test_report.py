"""Success rate, binomial SE, Q-score; CSV, Markdown in the paper's layout, Figure 4 style PNG."""

import csv
import math

from hypothesis import given
from hypothesis import strategies as st

from recospec.train.report import TrialResult, markdown, plot, summarize, write_csv


def trial(method, success, q, failure="fallen_can_on_table", seed=0, i=0):
    return TrialResult("soda_can_disposal", method, seed, failure, i, 10_000 + i, success, q,
                       300, 0, "", "ppo")


@given(st.lists(st.tuples(st.booleans(), st.floats(0, 1)), min_size=1, max_size=60))
def test_pooled_rates_and_binomial_se(rows):
    results = [trial("M4", s, q, i=i) for i, (s, q) in enumerate(rows)]
    pooled = next(s for s in summarize(results) if s.failure == "all")
    n, k = len(rows), sum(s for s, _ in rows)
    assert pooled.trials == n and pooled.successes == k
    assert math.isclose(pooled.success_rate, k / n)
    assert math.isclose(pooled.se, math.sqrt((k / n) * (1 - k / n) / n))
    assert math.isclose(pooled.qscore, sum(q for _, q in rows) / n, abs_tol=1e-12)


def test_seeds_pool_and_failures_split(tmp_path):
    results = [trial("M4", True, 1.0, seed=0), trial("M4", False, 0.3, seed=1),
               trial("M4", False, 0.0, "can_held_not_released", seed=1),
               trial("M1", False, 0.3, seed=None)]
    summaries = summarize(results)
    pooled = {s.method: s for s in summaries if s.failure == "all"}
    assert pooled["M4"].trials == 3 and pooled["M4"].seeds == "0 1"
    assert pooled["M1"].seeds == "-"
    assert [s.method for s in summaries if s.failure == "all"] == ["M1", "M4"]
    text = markdown(summaries)
    assert "| Task | Method | Trials | Success rate | Binomial SE | SE across seeds | Q-score |" \
        in text
    # seeds 0 and 1 succeed in 1/1 and 0/2: the SE of the mean of (1.0, 0.0) is 0.5
    assert "| soda_can_disposal | M4 | 3 | 0.33 | 0.27 | 0.50 | 0.43 | ppo | 0 1 |" in text
    assert "| soda_can_disposal | M1 | 1 | 0.00 | 0.00 | - |" in text
    write_csv(summaries, tmp_path / "r.csv")
    with open(tmp_path / "r.csv") as f:
        rows = list(csv.DictReader(f))
    assert {(r["method"], r["failure"]) for r in rows} >= {("M4", "all"), ("M4", "can_held_not_released")}
    assert {r["seed_se"] for r in rows if r["method"] == "M1"} == {"-"}
    plot(summaries, tmp_path / "r.png", title="t")
    assert (tmp_path / "r.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@given(st.lists(st.lists(st.booleans(), min_size=1, max_size=8), min_size=2, max_size=5))
def test_the_se_across_seeds_is_that_of_the_mean_of_per_seed_rates(per_seed):
    import statistics

    results = [trial("M4", s, 0.5, seed=seed, i=i) for seed, rows in enumerate(per_seed)
               for i, s in enumerate(rows)]
    pooled = next(s for s in summarize(results) if s.failure == "all")
    rates = [sum(rows) / len(rows) for rows in per_seed]
    assert pooled.seed_rates == tuple(rates)
    assert math.isclose(pooled.seed_se, statistics.stdev(rates) / math.sqrt(len(rates)),
                        abs_tol=1e-12)
