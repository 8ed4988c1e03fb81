"""The benchmark runner and plots on a tiny grid (no learning-quality checks here)."""

import sys
from pathlib import Path

import pandas as pd
import pytest
import torch as th

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import plots, run
from benchmarks.presets import PRESETS, run_settings

th.set_num_threads(1)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    assert run.main(["--preset", "tiny", "--algorithms", "td3", "--seeds", "0", "--out", str(out)]) == 0
    return out


def test_runner_writes_a_tidy_csv(results):
    path = run.run_path(results, "tiny", "td3", "Pendulum-v1", 0)
    frame = pd.read_csv(path)
    assert list(frame.columns[: len(run.COLUMNS)]) == run.COLUMNS
    assert frame["update"].tolist() == [100, 200]  # every eval_freq = 100 updates of 200
    assert set(frame["algorithm"]) == {"td3"} and set(frame["task"]) == {"Pendulum-v1"}
    assert (frame["eval_episodes"] == PRESETS["tiny"].eval_episodes).all()
    assert frame["bias"].tolist() == pytest.approx((frame["q_estimate"] - frame["q_true"]).tolist())
    assert frame[["eval_return_mean", "eval_return_std", "q_estimate", "q_true"]].notna().all().all()
    assert path.with_suffix(".json").exists()
    assert not path.with_suffix(".partial.csv").exists()


def test_runner_skips_done_runs(results, capsys):
    path = run.run_path(results, "tiny", "td3", "Pendulum-v1", 0)
    before = path.stat().st_mtime_ns
    assert run.main(["--preset", "tiny", "--algorithms", "td3", "--seeds", "0", "--out", str(results)]) == 0
    assert "0 to run" in capsys.readouterr().out
    assert path.stat().st_mtime_ns == before


def test_shards_split_the_grid_disjointly():
    grid = PRESETS["quick"].grid()
    parts = [run.shard(grid, f"{i}/4") for i in range(1, 5)]
    assert sum(len(p) for p in parts) == len(grid)
    assert set().union(*map(set, parts)) == set(grid)
    assert all(not set(a) & set(b) for k, a in enumerate(parts) for b in parts[k + 1 :])
    with pytest.raises(ValueError):
        run.shard(grid, "5/4")


def test_list_with_shard(results, capsys):
    run.main(["--preset", "tiny", "--out", str(results), "--shard", "1/2", "--list"])
    first = capsys.readouterr().out.splitlines()
    run.main(["--preset", "tiny", "--out", str(results), "--shard", "2/2", "--list"])
    second = capsys.readouterr().out.splitlines()
    runs = [line[6:] for line in first + second]
    assert len(runs) == len(set(runs)) == len(PRESETS["tiny"].grid())
    assert "done  td3 Pendulum-v1 0" in first + second


def test_settings_come_from_the_yaml_with_the_preset_overrides():
    quick = PRESETS["quick"]
    td3 = run_settings(quick, "td3", "Pendulum-v1")
    assert td3["callback"] == "sb3_ad3.NoiseDecayCallback" and td3["gamma"] == 0.9 and td3["batch_size"] == 200
    assert td3["learning_starts"] == 1000 and td3["n_timesteps"] == 1000 + quick.updates["Pendulum-v1"]
    assert td3["policy_kwargs"]["net_arch"] == [64, 64]
    uad3 = run_settings(quick, "uad3", "AD3/Maze1-v1")
    assert uad3["n_timesteps"] == 200 * quick.updates["AD3/Maze1-v1"]
    tqc = run_settings(quick, "tqc", "Pendulum-v1")
    assert "noise_type" not in tqc and "policy_delay" not in tqc and tqc["policy_kwargs"]["n_critics"] == 2
    assert run_settings(quick, "ad3-proof", "Pendulum-v1")["sign_rule"] == "proof"
    paper = run_settings(PRESETS["paper"], "ad3", "Pendulum-v1")
    assert paper["n_timesteps"] == 830_000 and paper["learning_starts"] == 30_000


def test_plots_run_on_the_results(results, tmp_path):
    output = plots.make_all([results], tmp_path)
    assert "fig5_classic.png" in output["figures"] and "bias.png" in output["figures"]
    assert (tmp_path / "fig5_classic.png").stat().st_size > 0
    assert "Pendulum-v1" in output["summary"].read_text()


def test_pairwise_claims_separate_only_what_differs():
    """P(X > Y) and the difference of means, with their intervals, on scores made to differ or not."""
    import numpy as np

    rng = np.random.default_rng(0)
    low = rng.uniform(0.0, 0.4, size=(5, 2))
    high = rng.uniform(0.6, 1.0, size=(5, 2))
    apart = plots.pair_intervals(high, low, reps=200)
    assert apart["p_improve"] == (1.0, 1.0, 1.0)  # every run of X above every run of Y, in every resample
    assert apart["difference"][1] > 0.2
    assert plots.pair_intervals(low, high, reps=200)["p_improve"] == (0.0, 0.0, 0.0)
    same = plots.pair_intervals(low, low[::-1].copy(), reps=200)
    assert same["p_improve"][0] == pytest.approx(0.5, abs=0.05)  # ties count one half
    assert same["p_improve"][1] < 0.5 < same["p_improve"][2]
    assert same["difference"][1] < 0 < same["difference"][2]


def test_pairwise_table_and_per_task_counts():
    rows = []
    for seed in range(3):
        for task, base in (("A", 0.0), ("B", 10.0)):
            rows.append(dict(algorithm="ad3", task=task, seed=seed, final_return=base + 5 + seed, final_score=0.9,
                             auc_score=0.2, final_bias=1.0 + seed))
            rows.append(dict(algorithm="td3", task=task, seed=seed, final_return=base - 5 - seed, final_score=0.1,
                             auc_score=0.2, final_bias=-4.0 - seed))
    scores = pd.DataFrame(rows)
    lines = plots.pairwise_table(scores)
    body = [line for line in lines[2:] if line.startswith("| AD3 vs TD3")]
    assert [line.split(" | ")[1] for line in body] == ["A", "B", "all tasks above"]
    assert all(line.split(" | ")[3] == "1.00 [1.00, 1.00]" for line in body)  # final scores: X always above
    assert all(line.split(" | ")[4] == "0.50 [0.50, 0.50]" for line in body)  # AUC scores: all tied
    assert body[0].split(" | ")[-1].startswith("-3.00 [")  # |bias| 2 - 5 on A: X is 3 closer to the truth
    assert body[0].split(" | ")[-2].startswith("+12.00 [")  # raw final-return difference on A: 6 - (-6)
    assert len(lines) == 5  # no row for pairs whose algorithms did not run
