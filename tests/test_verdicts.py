"""The studies' words and intervals (benchmarks.verdicts): the API the studies call, on small cases. The procedures'
levels are simulated in ``tests/test_calibration.py``."""

import math
import pickle

import numpy as np
import pandas as pd
import pytest

from benchmarks import verdicts
from benchmarks.verdicts import Interval


def _scores():
    return pd.DataFrame(
        {
            "algorithm": ["a"] * 3 + ["b"] * 3,
            "seed": [2, 0, 1, 0, 1, 2],
            "final_return": [3.0, 1.0, 2.0, -1.0, 0.0, 1.0],
        }
    )


def test_difference_and_mean_interval_read_the_seeds_in_order():
    scores = _scores()
    assert list(verdicts.values(scores, "a", "final_return")) == [1.0, 2.0, 3.0]
    d = verdicts.difference(scores, "a", "b")
    assert d.method == "Welch" and d[0] == pytest.approx(2.0)
    assert tuple(d) == tuple(verdicts.welch(np.array([1.0, 2.0, 3.0]), np.array([-1.0, 0.0, 1.0])))
    level = verdicts.mean_interval(np.array([1.0, 2.0, 3.0]))
    assert level.method == "Student" and level[0] == pytest.approx(2.0)


def test_side_and_word():
    assert verdicts.side((1.0, 0.5, 1.5)) == 1 and verdicts.side((-1.0, -1.5, -0.5)) == -1
    assert verdicts.side((0.0, -1.0, 1.0)) == 0 and verdicts.side(Interval(1.0, np.nan, np.nan)) == 0
    assert verdicts.word([1, 1]) == "reproduced" and verdicts.word([1, 0]) == "partly"
    assert verdicts.word([1, -1]) == "contradicted" and verdicts.word([0, 0]) == "not established"
    p = Interval(0.9, np.nan, np.nan, "permutation", center=0.5, p_value=0.04)
    assert verdicts.side(p) == 1 and verdicts.side(Interval(0.9, np.nan, np.nan, center=0.5, p_value=0.1)) == 0


def test_fmt_and_allows():
    assert verdicts.fmt(Interval(1.0, -2.0, 3.0)) == "+1.0 [-2.0, +3.0]"
    assert verdicts.fmt(Interval(-500.0, np.nan, np.nan)) == "-500.0 [undefined: no spread]"
    assert "p = 0.10" in verdicts.fmt(Interval(1.0, np.nan, np.nan, center=0.5, p_value=0.1))
    assert verdicts.allows((0.0, -128.0, 50.0), digits=0) == "from 128 worse to 50 better"


def test_at_budget():
    assert verdicts.at_budget("contradicted", 20_000, 800_000) == verdicts.NOT_AT_BUDGET
    assert verdicts.at_budget("reproduced", 20_000, 800_000) == "reproduced"
    assert verdicts.at_budget("contradicted", 800_000, 800_000) == "contradicted"


def test_missing_scores_leave_the_interval_undefined():
    interval = verdicts.welch(np.array([1.0, np.nan, 2.0]), np.array([0.0, 1.0]))
    assert all(math.isnan(v) for v in interval) and verdicts.side(interval) == 0


def test_interval_pickles_with_its_attributes():
    interval = Interval(1.0, 0.0, 2.0, method="Welch", center=0.0, p_value=0.3)
    back = pickle.loads(pickle.dumps(interval))
    assert tuple(back) == (1.0, 0.0, 2.0) and back.method == "Welch" and back.p_value == 0.3


def test_calibration_note_names_the_rates():
    text = "\n".join(verdicts.calibration_note(3))
    assert "18.7%" in text and "Welch" in text and "cannot separate" in text


def test_aggregate_scores_rest_on_fixed_references():
    """A task's score is (return - random) / (best - random) from the stored references: adding a run moves no
    other run's score; the comparison's interval comes from the flip test over tasks."""
    from benchmarks import aggregate

    refs = pd.DataFrame({"task": ["A-v0", "B-v0"], "random_return": [0.0, -100.0], "upper_return": [10.0, 0.0]})
    runs = pd.DataFrame(
        {
            "algorithm": ["x", "y", "x", "y"],
            "task": ["A-v0", "A-v0", "B-v0", "B-v0"],
            "seed": [0, 0, 0, 0],
            "final_return": [5.0, 2.0, -50.0, -75.0],
            "auc_return": [4.0, 1.0, -60.0, -80.0],
        }
    )
    scores = aggregate.normalise(runs, refs)
    assert scores["final_score"].tolist() == pytest.approx([0.5, 0.2, 0.5, 0.25])
    more = pd.concat([runs, runs.assign(algorithm="z", final_return=1e6)], ignore_index=True)
    assert aggregate.normalise(more, refs)["final_score"][:4].tolist() == pytest.approx([0.5, 0.2, 0.5, 0.25])
    with pytest.raises(KeyError):
        aggregate.normalise(runs.assign(task="C-v0"), refs)
