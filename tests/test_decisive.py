"""The decisive preset: its borrowed runs are the runs it would run itself, and the runner never runs them."""

import json

import pytest

from benchmarks import run
from benchmarks.presets import PRESETS, Borrowed, run_settings

DECISIVE = PRESETS["decisive"]


def test_every_borrowed_run_has_the_settings_the_preset_would_give_it():
    """A borrowed run counts only if its lender ran it with the settings the decisive preset would: same YAML entry,
    budget, learning start, networks and evaluation protocol."""
    borrowed = [r for r in DECISIVE.grid() if DECISIVE.source(r) != "decisive"]
    assert len(borrowed) == 144  # 4 algorithms x 11 tasks x seeds 0-2, and 3 algorithms x 2 tasks x seeds 3-4
    protocol = ("eval_freq", "eval_episodes", "n_states", "truth_every", "learning_starts", "net_arch")
    for algorithm, task, seed in borrowed:
        lender = PRESETS[DECISIVE.source((algorithm, task, seed))]
        assert seed in lender.seeds and task in lender.tasks and algorithm in lender.algorithms
        assert run_settings(lender, algorithm, task) == run_settings(DECISIVE, algorithm, task)
        assert all(getattr(lender, key) == getattr(DECISIVE, key) for key in protocol)


def test_the_plan_counts():
    """Five seeds of each of the six algorithms on each of the 11 tasks; UTD3 and AD3-fixed never borrowed."""
    grid = DECISIVE.grid()
    assert len(grid) == 6 * 11 * 5 and len(set(grid)) == len(grid)
    assert all(DECISIVE.source(r) == "decisive" for r in grid if r[0] == "utd3")
    fixed = [r for r in grid if r[0] == "ad3-fixed" and DECISIVE.source(r) != "decisive"]
    assert {r[1] for r in fixed} == {"AD3/AcrobotContinuous-v0", "AD3/RobotArm5-v1"} and {r[2] for r in fixed} == {3, 4}


def test_a_lender_is_the_first_that_holds_the_run():
    lender = Borrowed("arm", ("td3",), ("AD3/RobotArm2-v1",), (0,))
    assert lender.holds(("td3", "AD3/RobotArm2-v1", 0)) and not lender.holds(("td3", "AD3/RobotArm2-v1", 1))


def test_list_names_lenders_and_missing_runs_and_never_runs_them(tmp_path, capsys, monkeypatch):
    """In an empty results folder every borrowed run is missing (its lender's folder is empty) and is not in the
    runs to do; with the lender's CSV in place it is done."""
    task = "Pendulum-v1"
    assert run.main(["--preset", "decisive", "--tasks", task, "--out", str(tmp_path), "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "missing  td3 Pendulum-v1 0  (from control)" in lines
    assert "todo  td3 Pendulum-v1 3" in lines and "todo  utd3 Pendulum-v1 0" in lines
    lent = run.run_path(tmp_path, "control", "td3", task, 0)
    lent.parent.mkdir(parents=True)
    lent.write_text("algorithm\n")
    assert run.main(["--preset", "decisive", "--tasks", task, "--out", str(tmp_path), "--list"]) == 0
    assert "done  td3 Pendulum-v1 0  (from control)" in capsys.readouterr().out.splitlines()
    ran = []
    monkeypatch.setattr(run, "execute", lambda *a, **k: ran.append(a[1:4]) or pytest.skip("not run"))
    monkeypatch.setattr(run, "check_clean", lambda *a, **k: None)
    with pytest.raises(pytest.skip.Exception):
        run.main(["--preset", "decisive", "--tasks", task, "--algorithms", "td3", "--out", str(tmp_path)])
    assert ran and all(r[2] in (3, 4) for r in ran)  # seeds 0-2 of TD3 are the control grid's


def test_the_borrowed_runs_are_committed():
    """Every borrowed run's CSV and JSON are in the lender's committed results folder."""
    for r in DECISIVE.grid():
        if DECISIVE.source(r) != "decisive":
            path = run.run_path(run.DEFAULT_OUT, DECISIVE.source(r), *r)
            assert path.exists() and json.loads(path.with_suffix(".json").read_text())["seed"] == r[2]
