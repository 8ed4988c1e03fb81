"""The decisive grid's analysis (benchmarks.decisive_study): the plan's steps on hand-computed cases."""

import math

import numpy as np
import pandas as pd
import pytest

from benchmarks import decisive_study as study
from benchmarks import verdicts
from benchmarks.presets import Borrowed, Preset

H = {h.name: h for h in study.HYPOTHESES}


def test_the_registered_hypotheses():
    """The plan's five primary contrasts and two secondary ones, with the paper's side and the margins it set."""
    assert [(h.name, h.x, h.y, h.sided, h.primary) for h in study.HYPOTHESES] == [
        ("H1", "ad3", "td3", True, True),
        ("H2", "ad3", "ad3-fixed", True, True),
        ("H3", "uad3", "uddpg", True, True),
        ("H4", "uad3", "utd3", True, True),
        ("H5", "utd3", "uddpg", False, True),
        ("D1", "utd3", "td3", False, False),
        ("D2", "uad3", "ad3", False, False),
    ]
    assert H["H2"].margin == H["H5"].margin == 0.05 and H["H1"].margin is None


def test_holm_by_hand():
    # sorted: 0.01 <= 0.05/5, 0.012 <= 0.05/4, 0.03 > 0.05/3: stop, so the two smallest only
    assert study.holm([0.01, 0.04, 0.03, 0.5, 0.012]) == [True, False, False, False, True]
    # every one small enough at its rank: 0.001 <= .01, 0.002 <= .0125, 0.003 <= .0167, 0.004 <= .025, 0.049 <= .05
    assert study.holm([0.049, 0.004, 0.003, 0.002, 0.001]) == [True] * 5
    # the smallest fails its bound: nothing is rejected, even a p-value under 0.05
    assert study.holm([0.011, 0.02, 0.03, 0.04, 0.045]) == [False] * 5
    assert study.holm([math.nan, 0.001]) == [False, True]


def test_words_sided_and_two_sided():
    assert study.hypothesis_word(H["H1"], (0.1, 0.02, 0.2)) == "reproduced"
    assert study.hypothesis_word(H["H1"], (-0.1, -0.2, -0.02)) == "contradicted"
    assert study.hypothesis_word(H["H1"], (0.1, -0.02, 0.2)) == "not established"
    assert study.hypothesis_word(H["H5"], (0.1, 0.02, 0.2)) == "UTD3 above UDDPG"
    assert study.hypothesis_word(H["H5"], (-0.1, -0.2, -0.02)) == "UDDPG above UTD3"


def _scores(shift: dict[str, float], noise: float = 0.01) -> pd.DataFrame:
    """Normalised scores on the 11 tasks, 5 seeds each: algorithm a scores 0.5 + shift[a] + a fixed small wobble."""
    rows = []
    for t, task in enumerate(study.DECISIVE.tasks):
        for algorithm, delta in shift.items():
            for seed in range(5):
                wobble = noise * math.sin(1.0 + 3 * t + 7 * seed + 0.37 * sum(map(ord, algorithm)))
                value = 0.5 + delta + wobble
                rows.append(
                    {"algorithm": algorithm, "task": task, "seed": seed, "final_score": value, "auc_score": value - 0.1}
                )
    return pd.DataFrame(rows)


def test_a_lead_on_every_task_is_reproduced_with_a_small_flip_p():
    scores = _scores({"ad3": 0.2, "td3": 0.0})
    result = study.decide(scores, H["H1"], "final", list(study.DECISIVE.tasks))
    assert result["word"] == "reproduced" and len(result["tasks"]) == 11
    assert result["iqm"][0] == pytest.approx(0.2, abs=0.02) and result["iqm"][1] > 0
    # the mean: only the observed pattern and its mirror are as extreme; the IQM trims the extreme tasks, so the
    # patterns that flip only a trimmed arm task are as extreme too
    assert result["p_value"] == pytest.approx(2 / 2**11) and 2 / 2**11 <= result["iqm_p"] <= 8 / 2**11


def test_equivalence_against_the_registered_margin():
    tasks = list(study.DECISIVE.tasks)
    close = study.decide(_scores({"ad3": 0.0, "ad3-fixed": 0.0}), H["H2"], "final", tasks)
    assert close["equivalent"] and -0.05 < close["iqm90"][1] and close["iqm90"][2] < 0.05
    assert close["word"] == "not established"  # equivalent, and not separated
    far = study.decide(_scores({"ad3": 0.0, "ad3-fixed": 0.0}, noise=0.2), H["H2"], "final", tasks)
    assert not far["equivalent"]  # wobbles of 0.2 leave an interval wider than the margin
    assert "equivalent" not in study.decide(_scores({"ad3": 0.0, "td3": 0.0}), H["H1"], "final", tasks)


def test_decide_all_applies_holm_to_the_five_primary_final_tests_only():
    scores = _scores({"td3": 0.0, "ad3": 0.3, "ad3-fixed": 0.3, "uddpg": 0.0, "utd3": 0.0, "uad3": 0.3})
    tasks_of = {h.name: list(study.DECISIVE.tasks) for h in study.HYPOTHESES}
    table = study.decide_all(scores, tasks_of)
    primary = table[table["primary"]]
    assert list(primary["hypothesis"]) == ["H1", "H2", "H3", "H4", "H5"] and set(primary["measure"]) == {"final"}
    words = dict(zip(primary["hypothesis"], primary["holm_word"], strict=True))
    # flip p of at most 8/2048 for the three leads of 0.3; H2 and H5 have no lead (their p is large)
    assert words == {
        "H1": "reproduced",
        "H2": "not established",
        "H3": "reproduced",
        "H4": "reproduced",
        "H5": "not established",
    }
    assert (table.loc[~table["primary"], "holm_word"] == "").all()
    d2 = table[(table["hypothesis"] == "D2") & (table["measure"] == "final")].iloc[0]
    assert d2["word"] == "not established" and d2["iqm"] == pytest.approx(0.0, abs=0.02)  # same shift


def _write_run(path, updates, returns, lam=None):
    path.parent.mkdir(parents=True, exist_ok=True)
    frame = pd.DataFrame(
        {
            "update": updates,
            "eval_return_mean": returns,
            "lambda_mean": lam if lam is not None else [np.nan] * len(updates),
            "git_commit": ["abcdef0123"] * len(updates),
            "wall_s": np.arange(len(updates), dtype=float),
        }
    )
    frame.to_csv(path, index=False)


def test_runs_are_read_from_their_lenders_at_the_budget(tmp_path):
    preset = Preset(
        name="mine",
        algorithms=("td3", "ad3"),
        tasks=("AD3/Maze1-v1",),
        seeds=(0, 1),
        updates={"AD3/Maze1-v1": 2_000},
        borrowed=(Borrowed("other", ("td3",), ("AD3/Maze1-v1",), (0,)),),
    )
    _write_run(tmp_path / "other" / "AD3_Maze1-v1" / "td3__seed0.csv", [500, 1000, 1500, 2000, 2500], [1, 2, 3, 4, 99])
    _write_run(tmp_path / "mine" / "AD3_Maze1-v1" / "td3__seed1.csv", [500, 1000], [1, 2])
    _write_run(tmp_path / "mine" / "AD3_Maze1-v1" / "ad3__seed0.csv", [500, 1000, 1500, 2000], [0, 0, 6, 12], [0.4] * 4)
    scores, states = study.load_scores(tmp_path, preset)
    state = {(r.algorithm, r.seed): (r.state, r.source) for r in states.itertuples()}
    assert state == {
        ("td3", 0): ("done", "other"),
        ("td3", 1): ("unfinished", "mine"),
        ("ad3", 0): ("done", "mine"),
        ("ad3", 1): ("missing", "mine"),
    }
    td3 = scores[scores["algorithm"] == "td3"].iloc[0]
    # read at the budget: the evaluation at 2,500 is past it; final = mean of the last 3 of 1, 2, 3, 4; AUC = mean
    assert td3["final_return"] == pytest.approx(3.0) and td3["auc_return"] == pytest.approx(2.5)
    ad3 = scores[scores["algorithm"] == "ad3"].iloc[0]
    assert ad3["final_return"] == pytest.approx(6.0) and ad3["lambda_mean"] == pytest.approx(0.4)
    assert ad3["commit"] == "abcdef0" and math.isnan(ad3["lambda_q50"])


def test_a_non_finite_return_is_an_error_naming_the_file(tmp_path):
    path = tmp_path / "run.csv"
    _write_run(path, [500, 1000], [1.0, np.inf])
    with pytest.raises(ValueError, match=r"run\.csv: a test return is not finite"):
        study.read_run(path, 1000)


def test_the_page_on_the_committed_results(tmp_path):
    """The page builds from the committed runs and says interim exactly when runs are missing."""
    table = study.make_page(out=tmp_path)
    _, states = study.load_scores()
    page = (tmp_path / "verdicts.md").read_text()
    assert ("Interim" in page) == bool((states["state"] != "done").any())
    assert set(table["hypothesis"]) == set(H) and (tmp_path / "verdicts.csv").exists()
    # the IQM point of each row is the weighted IQM of the per-task differences the page's scores give
    scores = pd.read_csv(tmp_path / "scores.csv")
    row = table[(table["hypothesis"] == "H1") & (table["measure"] == "final")].iloc[0]
    tasks = study.complete_tasks(scores, ("ad3", "td3"), range(5))
    d = [
        scores[(scores.task == t) & (scores.algorithm == "ad3")].final_score.mean()
        - scores[(scores.task == t) & (scores.algorithm == "td3")].final_score.mean()
        for t in tasks
    ]
    assert row["tasks"] == len(tasks)
    if tasks:
        assert row["iqm"] == pytest.approx(float(verdicts.weighted_iqm(np.array(d), verdicts.family_weights(tasks))))


def test_three_to_five_recomputes_each_hypothesis_from_seeds_0_to_2():
    scores = _scores({"td3": 0.0, "ad3": 0.2, "ad3-fixed": 0.0, "uddpg": 0.0, "utd3": 0.0, "uad3": 0.0})
    scores.loc[(scores["algorithm"] == "ad3") & (scores["seed"] <= 2), "final_score"] -= 0.2  # the lead is 3-4's
    tasks_of = {h.name: list(study.DECISIVE.tasks) for h in study.HYPOTHESES}
    lines = study.three_to_five(scores, study.decide_all(scores, tasks_of), tasks_of)
    h1 = next(line for line in lines if line.startswith("| H1 | AD3 - TD3 | final"))
    three = study.decide(scores[scores["seed"] <= 2], H["H1"], "final", tasks_of["H1"])
    assert three["word"] == "not established" and abs(three["iqm"][0]) < 0.02
    cells = [c.strip() for c in h1.strip("|").split("|")]
    assert cells[3] == study._interval(*three["iqm"]) and cells[4] == "not established" and cells[6] == "reproduced"


def _table(words: dict[str, str], equivalent: dict[str, bool] | None = None) -> pd.DataFrame:
    """A verdicts table with the given Holm words (primary) or words (D1, D2) and equivalence results."""
    rows = []
    for h in study.HYPOTHESES:
        for measure in ("final", "AUC"):
            word = words.get(h.name, "not established")
            rows.append(
                {
                    "hypothesis": h.name,
                    "measure": measure,
                    "iqm": 0.1,
                    "iqm_low": -0.05,
                    "iqm_high": 0.2,
                    "iqm90_low": -0.01,
                    "iqm90_high": 0.04,
                    "word": word,
                    "holm_word": word if h.primary and measure == "final" else "",
                    "equivalent": (equivalent or {}).get(h.name, False) if h.margin else "",
                }
            )
    return pd.DataFrame(rows)


def test_the_user_sentences_follow_the_plans_outcomes():
    weight, lead = study.user_sentences(
        _table({"H1": "reproduced", "H3": "reproduced", "H4": "reproduced"}, {"H2": True}),
        {"ad3": 300.0, "ad3-fixed": 200.0},
    )
    assert "buys no return that a fixed lambda = 0.5 does not" in weight and "200 s against AD3's 300 s" in weight
    assert "not the weight's adaptation" in weight
    assert "the combined critic's, not the data regime's alone" in lead
    weight, _ = study.user_sentences(_table({"H1": "not established"}, {"H2": True}))
    assert "buys no return" in weight and "not the weight's adaptation" not in weight  # H1 not reproduced
    weight, lead = study.user_sentences(_table({}))
    assert "is not established" in weight and "equivalence within +/-0.05 is not shown" in weight
    assert "not told apart" in lead and "the data regime's" in lead
    weight, _ = study.user_sentences(_table({"H2": "reproduced"}))
    assert "adaptive weight returns more than a fixed lambda = 0.5" in weight
    weight, _ = study.user_sentences(_table({"H2": "contradicted"}))
    assert "a fixed lambda = 0.5 returns more than AD3's adaptive weight" in weight
    _, lead = study.user_sentences(_table({"H3": "reproduced", "H4": "contradicted"}))
    assert "UTD3 beats UAD3 on the same data" in lead
    _, lead = study.user_sentences(_table({"H3": "reproduced", "H5": "UTD3 above UDDPG"}))
    assert "is the twin critics'" in lead
    _, lead = study.user_sentences(_table({"H5": "UTD3 above UDDPG"}, {"H5": True}))
    assert "the data regime's" in lead  # the plan: H5 not established "(or equivalent)"
    weight, _ = study.user_sentences(_table({"H2": "not established"}))
    assert "not established after Holm's correction" in weight
    _, lead = study.user_sentences(_table({"H3": "contradicted"}))
    assert "the plan names no reading for this outcome" in lead


def test_the_iqm_flip_test_has_a_floor_that_the_mean_has_not():
    """At the 11 tasks' family weights, every d_t positive (effect 5 SDs) always gives the weighted mean its smallest
    p-values, but the weighted IQM only sometimes reaches 0.01 (patterns flipping trimmed tasks are as extreme)."""
    row = study.resolution(study.DECISIVE.tasks, effects=(5.0,), draws=60).iloc[0]
    assert row["all d_t > 0"] == 1.0 and row["mean p <= 0.01"] == 1.0 and row["IQM p <= 0.05"] >= 0.95
    assert 0.2 < row["IQM p <= 0.01"] < 0.95
    d = np.linspace(0.5, 1.5, 11)  # unanimous, all distinct
    w = verdicts.family_weights(study.DECISIVE.tasks)
    assert float(verdicts.flip_pvalues(d, w, "mean")) == pytest.approx(2 / 2**11)
    assert float(verdicts.flip_pvalues(d, w, "iqm")) > 2 / 2**11


def test_the_borrowed_check_compares_borrowed_with_new_seeds_task_by_task():
    scores = _scores({"td3": 0.0, "ad3-fixed": 0.0, "uddpg": 0.0, "utd3": 0.0}, noise=0.0)
    lent = [study.DECISIVE.source((r.algorithm, r.task, r.seed)) != "decisive" for r in scores.itertuples()]
    scores.loc[lent, "final_score"] += 0.1  # every borrowed run 0.1 higher
    rows = {r["algorithm"]: r for r in study.borrowed_check(scores)}
    assert set(rows) == {"TD3", "AD3-fixed", "UDDPG"}  # UTD3 is never borrowed
    assert rows["UDDPG"]["tasks"] == "11 (seeds 0-2 borrowed)"
    assert rows["TD3"]["tasks"] == "9 (seeds 0-2 borrowed)"  # on Acrobot and RobotArm5 all five are borrowed
    assert rows["AD3-fixed"]["tasks"] == "2 (seeds 3-4 borrowed)"
    assert all(r["borrowed - new (family-weighted mean)"] == "+0.100" for r in rows.values())


def test_the_sensitivity_rows_weights_and_a_family_left_out():
    """Exploratory rows: the registered test, every task weighing the same (checked by hand against the flip test
    with equal weights), CartPole's upper reference doubled, and each family left out; without the six arms five
    tasks remain, whose 32 sign patterns cannot give a 95% interval, so even a unanimous lead is not established."""
    scores = _scores({"td3": 0.0, "ad3": 0.1, "ad3-fixed": 0.1, "uddpg": 0.0, "utd3": 0.0, "uad3": 0.02})
    raw = scores.rename(columns={"final_score": "final_return", "auc_score": "auc_return"})
    tasks = list(study.DECISIVE.tasks)
    references = pd.DataFrame({"task": tasks, "random_return": 0.0, "upper_return": 1.0})
    rows = study.sensitivity(raw, references, tasks)
    variants = [r["variant"] for r in rows]
    assert variants[:3] == [
        "registered (family weights, the plan's references)",
        "each task weighs 1/11",
        "CartPole's upper reference 2,000 (not 1,000)",
    ]
    assert len(variants) == 3 + 6 and "without RobotArm" in variants
    registered = study.decide(scores, H["H1"], "final", tasks)
    assert rows[0]["H1"].startswith(study._interval(*registered["iqm"][:3]))
    assert rows[0]["H1"].endswith("reproduced") and "H1" in rows[0]["Holm rejects"]
    d = np.asarray(registered["d"])
    uniform = verdicts.flip_interval(d, np.full(d.size, 1 / d.size), "iqm")
    assert rows[1]["H1"].startswith(study._interval(*uniform[:3]))
    no_arms = next(r for r in rows if r["variant"] == "without RobotArm")
    assert "inf" in no_arms["H1"] and no_arms["H1"].endswith("not established") and no_arms["Holm rejects"] == "none"
    # the doubled reference halves CartPole's normalised scores (random 0 here), before any test is run
    doubled = references.copy()
    doubled.loc[doubled["task"] == study.CARTPOLE, "upper_return"] = 2.0
    halved = study.aggregate.normalise(raw, doubled)
    cart = halved["task"] == study.CARTPOLE
    assert np.allclose(halved.loc[cart, "final_score"], raw.loc[cart, "final_return"] / 2)


def test_the_smallest_margin_is_the_larger_end_of_the_90_interval():
    table = pd.DataFrame(
        {
            "hypothesis": ["H2", "H2", "H5", "H1"],
            "measure": ["final", "AUC", "final", "final"],
            "margin": [0.05, 0.05, 0.05, math.nan],
            "iqm90_low": [-0.040, -0.2, -0.176, math.nan],
            "iqm90_high": [0.065, 0.01, 0.051, math.nan],
        }
    )
    assert study.smallest_margin(table) == {"H2": pytest.approx(0.065), "H5": pytest.approx(0.176)}
