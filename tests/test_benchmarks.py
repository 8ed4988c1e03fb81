"""The benchmark runner and plots on a tiny grid (no learning-quality checks here)."""

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch as th

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import plots, run
from benchmarks.presets import PAPER_ALGORITHMS, PRESETS, run_settings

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
    # Pendulum's episodes end at its 200-step time limit only: one finished by timestep 200, none terminated
    assert frame["train_episodes"].tolist() == (frame["timesteps"] // 200).tolist() == [1, 1]
    assert (frame["train_terminated"] == 0).all()
    assert path.with_suffix(".json").exists()
    assert not path.with_suffix(".partial.csv").exists()


def test_runner_reports_the_studies_final_return(tmp_path):
    """The runner's final return is the studies' one: the mean of the last plots.LAST evaluations, not the last."""
    overrides = {"updates": {"Pendulum-v1": 500}}
    result = run.execute("tiny", "td3", "Pendulum-v1", 0, str(tmp_path), overrides=overrides, allow_dirty=True)
    returns = pd.read_csv(run.run_path(tmp_path, "tiny", "td3", "Pendulum-v1", 0))["eval_return_mean"]
    assert len(returns) == 5 and plots.LAST == 3
    assert result["final"] == pytest.approx(returns.iloc[-3:].mean())
    assert result["final"] != pytest.approx(returns.iloc[-1])


def test_runner_counts_the_training_episodes_that_terminate(tmp_path):
    """CartPole's pole falls within a few dozen steps of the first policies: every training episode terminates
    (none reaches the 1,000-step time limit in 300 steps); the virtual-agent algorithms have no episodes."""
    task = "AD3/CartPoleContinuous-v0"
    overrides = {"tasks": (task,), "updates": {task: 200}}
    run.execute("tiny", "td3", task, 0, str(tmp_path), overrides=overrides, allow_dirty=True)
    frame = pd.read_csv(run.run_path(tmp_path, "tiny", "td3", task, 0))
    assert frame["train_episodes"].iloc[-1] >= 300 // 100  # 300 steps, episodes far shorter than 100
    assert frame["train_terminated"].tolist() == frame["train_episodes"].tolist()
    assert frame["train_episodes"].is_monotonic_increasing
    run.execute("tiny", "uad3", task, 0, str(tmp_path), overrides=overrides, allow_dirty=True)
    virtual = pd.read_csv(run.run_path(tmp_path, "tiny", "uad3", task, 0))
    assert virtual[["train_episodes", "train_terminated"]].isna().all().all()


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
    assert "With 1 seed a side" in output["summary"].read_text()  # one td3 run: the seeds from the data


def test_seeds_a_side_from_the_data():
    """summary.md's "N seeds a side" counts the seeds of the compared algorithms, a range where they differ."""

    def scores(cells):
        return pd.DataFrame([{"algorithm": a, "task": t, "seed": s} for (a, t), n in cells.items() for s in range(n)])

    assert plots.seeds_a_side(scores({("ad3", "Pendulum-v1"): 2, ("td3", "Pendulum-v1"): 2})) == "2 seeds"
    assert plots.seeds_a_side(scores({("ad3", "Maze1"): 3, ("td3", "Maze1"): 2, ("ad3", "Arm2"): 3})) == "2-3 seeds"
    # an algorithm in no pair does not count; none in a pair: every algorithm does
    assert plots.seeds_a_side(scores({("ad3", "Maze1"): 3, ("td3", "Maze1"): 3, ("tqc", "Maze1"): 1})) == "3 seeds"
    assert plots.seeds_a_side(scores({("tqc", "Maze1"): 1})) == "1 seed"


def test_pairwise_claims_separate_only_what_differs():
    """P(X > Y) and the difference of means, with their calibrated intervals, on scores made to differ or not: per
    task Welch's t and the permutation test; across 2 tasks the sign-flip test, which 2 tasks cannot decide."""
    import math

    import numpy as np

    from benchmarks import verdicts

    rng = np.random.default_rng(0)
    low = rng.uniform(0.0, 0.4, size=(5, 2))
    high = rng.uniform(0.6, 1.0, size=(5, 2))
    apart = plots.pair_intervals(high[:, :1], low[:, :1])
    assert apart["p_improve"][0] == 1.0 and apart["p_improve"].p_value == pytest.approx(2 / 252)
    assert verdicts.side(apart["p_improve"]) == 1 and apart["difference"][1] > 0.2
    assert plots.pair_intervals(low[:, :1], high[:, :1])["p_improve"][0] == 0.0
    same = plots.pair_intervals(low[:, :1], low[::-1, :1].copy())
    assert same["p_improve"][0] == pytest.approx(0.5)  # the same runs: ties count one half
    assert verdicts.side(same["p_improve"]) == 0
    assert same["difference"][1] < 0 < same["difference"][2]
    both = plots.pair_intervals(high, low)
    assert both["p_improve"][0] == 1.0 and both["difference"][1] == -math.inf  # 2 tasks: 2 / 4 patterns at least


def test_pairwise_table_and_per_task_counts():
    rows = []
    for seed in range(3):
        for task, base in (("A", 0.0), ("B", 10.0)):
            rows.append(
                dict(
                    algorithm="ad3",
                    task=task,
                    seed=seed,
                    final_return=base + 5 + seed,
                    final_score=0.9,
                    auc_score=0.2,
                    final_bias=1.0 + seed,
                )
            )
            rows.append(
                dict(
                    algorithm="td3",
                    task=task,
                    seed=seed,
                    final_return=base - 5 - seed,
                    final_score=0.1,
                    auc_score=0.2,
                    final_bias=-4.0 - seed,
                )
            )
    scores = pd.DataFrame(rows)
    lines = plots.pairwise_table(scores)
    body = [line for line in lines[2:] if line.startswith("| AD3 vs TD3")]
    assert [line.split(" | ")[1] for line in body] == ["A", "B", "all tasks above"]
    # final scores: X always above; AUC scores: all tied. Per task the permutation p of 3 against 3 (at least
    # 0.1); over the two tasks the sign-flip interval, unbounded at 2 tasks
    assert all(line.split(" | ")[3].startswith("1.00 (permutation p = 0.10)") for line in body[:2])
    assert all(line.split(" | ")[4].startswith("0.50 (permutation p = 1.00)") for line in body[:2])
    assert body[2].split(" | ")[3].startswith("1.00 [-inf, inf]")
    assert body[0].split(" | ")[-1].startswith("-3.00 [")  # |bias| 2 - 5 on A: X is 3 closer to the truth
    assert body[0].split(" | ")[-2].startswith("+12.00 [")  # raw final-return difference on A: 6 - (-6)
    assert len(lines) == 5  # no row for pairs whose algorithms did not run


def test_iid_bias_is_measured_on_the_same_states_for_both_families(tmp_path, monkeypatch):
    """TD3 (replay buffer) and UAD3 (virtual agents) of one task and seed: the IID-set bias of every
    evaluation comes from identical states, and those states are the ones their critics were asked about."""
    import numpy as np

    from sb3_ad3.common import callbacks

    drawn: dict[str, list] = {}
    asked: dict[str, list] = {}
    original_draw, original_q = callbacks.iid_observations, callbacks.q_estimates

    def draw(batched, n_states, seed, update):
        obs = original_draw(batched, n_states, seed, update)
        drawn.setdefault(current[0], []).append((update, obs.copy()))
        return obs

    def estimates(model, obs, batch_size=10_000):
        asked.setdefault(type(model).__name__, []).append(np.array(obs, copy=True))
        return original_q(model, obs, batch_size)

    current = [""]
    monkeypatch.setattr(callbacks, "iid_observations", draw)
    monkeypatch.setattr(callbacks, "q_estimates", estimates)
    for algorithm, name in (("td3", "TD3"), ("uad3", "UAD3")):
        current[0] = name
        run.execute("tiny", algorithm, "Pendulum-v1", 0, str(tmp_path), checkpoint_every=0)
    assert [u for u, _ in drawn["TD3"]] == [u for u, _ in drawn["UAD3"]] == [100, 200]
    for (_, a), (_, b) in zip(drawn["TD3"], drawn["UAD3"], strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(drawn["TD3"][0][1], drawn["TD3"][1][1])  # a fresh draw at every evaluation
    for name in ("TD3", "UAD3"):
        for _, obs in drawn[name]:
            assert any(q.shape == obs.shape and np.array_equal(q, obs) for q in asked[name])
    frames = {a: pd.read_csv(run.run_path(tmp_path, "tiny", a, "Pendulum-v1", 0)) for a in ("td3", "uad3")}
    for frame in frames.values():
        assert (frame["iid_states"] == PRESETS["tiny"].n_states).all()
        assert frame["iid_bias"].tolist() == pytest.approx((frame["iid_q_estimate"] - frame["iid_q_true"]).tolist())
        # the visited set: the greedy test episodes' states (4 episodes of Pendulum's 200 steps, capped at 200)
        assert (frame["visited_states"] == min(PRESETS["tiny"].n_states, 4 * 200)).all()
        assert frame[["visited_bias", "visited_q_true"]].notna().all().all()
    # the own-data measure differs by family: buffer states for TD3, the model's IID states for UAD3
    assert set(frames["td3"]["value_states_source"]) == {"buffer"}
    assert set(frames["uad3"]["value_states_source"]) == {"model"}


def test_runner_refuses_a_dirty_tree_for_the_repository_results(tmp_path, monkeypatch):
    monkeypatch.setattr(run, "git_commit", lambda: "0123abc-dirty")
    monkeypatch.setattr(run, "git_diff", lambda: "diff --git a/x b/x\n+change\n")
    with pytest.raises(SystemExit):  # argparse's error: commit first, or --allow-dirty
        run.main(["--preset", "tiny", "--algorithms", "td3", "--seeds", "0", "--out", str(run.REPO / "bench-tmp")])
    assert not (run.REPO / "bench-tmp").exists()
    with pytest.raises(run.DirtyTreeError, match="--allow-dirty"):
        run.check_clean(run.DEFAULT_OUT, "0123abc-dirty", allow_dirty=False)
    run.check_clean(run.DEFAULT_OUT, "0123abc", allow_dirty=False)  # clean: fine
    # outside the repository, or allowed: the run is written with its diff beside its JSON
    result = run.execute(
        "tiny", "td3", "Pendulum-v1", 0, str(tmp_path), {"updates": {"Pendulum-v1": 100}}, checkpoint_every=0
    )
    path = Path(result["path"])
    metadata = __import__("json").loads(path.with_suffix(".json").read_text())
    assert metadata["git_commit"] == "0123abc-dirty" and metadata["diff"] == path.with_suffix(".diff").name
    assert path.with_suffix(".diff").read_text().startswith("diff --git")


def test_bias_sets_table_compares_families_on_each_set():
    """Hand-built finals: UAD3's bias is larger on its own data, smaller on the shared sets."""
    rows = []
    for seed in range(3):
        for task in ("A", "B"):
            rows.append(
                dict(
                    algorithm="uad3",
                    task=task,
                    seed=seed,
                    final_bias=10.0 + seed,
                    final_bias_iid=1.0,
                    final_bias_visited=-0.5 - seed,
                )
            )
            rows.append(
                dict(
                    algorithm="ad3",
                    task=task,
                    seed=seed,
                    final_bias=0.5,
                    final_bias_iid=-6.0 - seed,
                    final_bias_visited=4.0,
                )
            )
    lines = plots.bias_sets_table(pd.DataFrame(rows))
    cells = {(line.split(" | ")[1], line.split(" | ")[2]): line.split(" | ") for line in lines[2:]}
    own, iid, visited = (
        cells[(label, "A")] for label in ("own data (Fig. 7)", "IID model states", "greedy-visited states")
    )
    assert own[3] == "+11.00 +/- 1.00" and own[4] == "+0.50 +/- 0.00"
    # |UAD3| always above |AD3|: at 3 seeds against 3 the permutation test's smallest p-value, 0.1
    assert own[5].startswith("+10.50 [") and own[7] == "0.00 (permutation p = 0.10) |"
    assert iid[5].startswith("+8.00 [") and iid[6].startswith("-6.00 [")  # 1 - (-7), |1| - |-7|
    assert iid[7] == "1.00 (permutation p = 0.10) |"
    assert visited[6].startswith("-2.50 [")  # |-1.5| - |4|
    # over both tasks, the sign-flip interval: 2 tasks cannot decide
    assert cells[("IID model states", "all tasks above")][7].startswith("1.00 [-inf, inf]")
    assert not any(line.startswith("| UDDPG") for line in lines)  # pairs that did not run have no rows


def test_width_scores_cut_longer_runs_at_the_common_budget(tmp_path):
    """A run longer than the budget counts its evaluations up to the budget only; shorter runs are left out."""
    for label, (algorithm, last, offset) in {"narrow": ("ad3", 3000, 0.0), "wide": ("ad3", 2000, 100.0)}.items():
        folder = tmp_path / label / "AD3_Maze3-v1"
        folder.mkdir(parents=True)
        updates = list(range(500, last + 1, 500))
        pd.DataFrame(
            {
                "algorithm": algorithm,
                "task": "AD3/Maze3-v1",
                "seed": 0,
                "update": updates,
                "eval_return_mean": [offset + u / 500 for u in updates],
            }
        ).to_csv(folder / "ad3__seed0.csv")
    short = tmp_path / "wide" / "AD3_Maze3-v1" / "td3__seed0.csv"
    pd.DataFrame(
        {"algorithm": "td3", "task": "AD3/Maze3-v1", "seed": 0, "update": [500, 1000], "eval_return_mean": [1.0, 2.0]}
    ).to_csv(short)
    scores = plots.width_scores(
        {"[8]": [tmp_path / "narrow"], "[16]": [tmp_path / "wide"]}, ["AD3/Maze3-v1"], ["ad3", "td3"], updates=2000
    )
    final = scores.set_index(["width", "algorithm"])["final_return"]
    assert final[("[8]", "ad3")] == pytest.approx((2 + 3 + 4) / 3)  # 2,500 and 3,000 dropped
    assert final[("[16]", "ad3")] == pytest.approx(100 + (2 + 3 + 4) / 3)
    assert ("[16]", "td3") not in final.index  # ended at 1,000 updates: not a run of this budget
    lines = plots.width_table(scores, ["[8]", "[16]"], pairs=(("ad3", "td3"),))
    assert len(lines) == 4 and "103.0 +/- 0.0 (1/1 > 0)" in lines[3]


def test_arm_diagnosis_finger_distance_by_hand():
    import math

    import numpy as np

    from benchmarks.arm_diagnosis import finger_goal
    from sb3_ad3.envs.robot_arm import RobotArmModel

    model = RobotArmModel(sections=2, box_size=0.1)
    # straight arm along x: finger at (1, 0); bent 90 degrees at the base: finger at (0, 1)
    states = np.array([[0.0, 0.0, 0.7, 0.0, 0.0], [math.pi / 2, 0.0, 0.0, 0.7, 0.0], [0.0, 0.0, 0.96, 0.04, 3.0]])
    distance, inside = finger_goal(model, states)
    np.testing.assert_allclose(distance, [0.3, 0.3, math.hypot(0.04, 0.04)], atol=1e-12)
    assert inside.tolist() == [False, False, True]  # |dx| = |dy| = 0.04 <= half the box


def test_arm_preset_is_fig3_at_v1_with_complete_tasks_first():
    preset = PRESETS["arm"]
    runs = preset.grid()
    assert len(runs) == 90 and {task for _, task, _ in runs} == {f"AD3/RobotArm{k}-v1" for k in range(2, 8)}
    # any prefix of 15 x k runs is k complete tasks (5 algorithms x 3 seeds), 2, 4 and 6 sections first
    order = list(dict.fromkeys(task for _, task, _ in runs))
    assert order[:3] == ["AD3/RobotArm2-v1", "AD3/RobotArm4-v1", "AD3/RobotArm6-v1"]
    for k, task in enumerate(order):
        block = runs[15 * k : 15 * (k + 1)]
        assert {t for _, t, _ in block} == {task}
        assert {(a, s) for a, _, s in block} == {(a, s) for a in preset.algorithms for s in (0, 1, 2)}
    settings = run_settings(preset, "uad3", "AD3/RobotArm6-v1")
    assert settings["policy_kwargs"]["net_arch"] == [400, 300]  # the YAML's own networks
    assert settings["n_timesteps"] == 20_000 * 200  # 200 virtual agents per iteration
    td3 = run_settings(preset, "td3", "AD3/RobotArm6-v1")
    assert td3["learning_starts"] == 1_000 and td3["buffer_size"] == 30_000 and td3["n_timesteps"] == 21_000


def test_runs_start_task_by_task_longest_first_within_a_task():
    preset = PRESETS["arm"]
    order = run.execution_order(list(reversed(preset.grid())), preset.tasks, preset.updates)
    tasks = [task for _, task, _ in order]
    blocks = list(dict.fromkeys(tasks))
    assert blocks == list(preset.tasks)  # RobotArm2, 4, 6, 3, 5, 7: each task whole before the next starts
    assert tasks == sorted(tasks, key=blocks.index)
    first = [algorithm for algorithm, task, _ in order if task == "AD3/RobotArm2-v1"]
    assert set(first[:6]) == {"ad3", "uad3"} and set(first[6:]) == {"ddpg", "td3", "uddpg"}  # longest first


def test_control_preset_runs_figs_2a_4_5_7c_task_by_task():
    preset = PRESETS["control"]
    runs = preset.grid()
    assert len(runs) == 75 and set(preset.algorithms) == {"ddpg", "td3", "ad3", "uad3", "uddpg"}
    assert set(preset.tasks) == {
        "AD3/Maze1-v1",
        "AD3/CartPoleContinuous-v0",
        "Pendulum-v1",
        "AD3/AcrobotContinuous-v0",
        "MountainCarContinuous-v0",
    }
    order = run.execution_order(runs, preset.tasks, preset.updates)
    tasks = [task for _, task, _ in order]
    assert list(dict.fromkeys(tasks)) == list(preset.tasks) and tasks == sorted(tasks, key=list(preset.tasks).index)
    assert tasks[0] == "Pendulum-v1"  # Fig. 5 (and 7(c)) first: they never ran in another preset
    assert preset.updates["AD3/CartPoleContinuous-v0"] == 30_000 == PRESETS["medium"].updates[tasks[-1]]
    for task in preset.tasks:
        settings = run_settings(preset, "ad3", task)
        assert settings["policy_kwargs"]["net_arch"] == [400, 300] and settings["learning_starts"] == 1_000


def test_delay_preset_is_td3_at_delay_1_with_the_control_settings():
    delay, control = PRESETS["delay"], PRESETS["control"]
    assert delay.grid() == [("td3-delay1", task, seed) for task in delay.tasks for seed in (0, 1, 2)]
    assert set(delay.tasks) == {"Pendulum-v1", "AD3/AcrobotContinuous-v0", "AD3/Maze1-v1"}
    for task in delay.tasks:
        delayed, own = run_settings(delay, "td3-delay1", task), run_settings(control, "td3", task)
        assert own["policy_delay"] == 2 and delayed.pop("policy_delay") == 1  # the one difference
        own.pop("policy_delay")
        assert delayed == own and delay.updates[task] == control.updates[task]
    model, _ = run.build_model("td3-delay1", "Pendulum-v1", run_settings(delay, "td3-delay1", "Pendulum-v1"), seed=0)
    assert type(model).__name__ == "TD3" and model.policy_delay == 1


def test_ablation_preset_departs_from_ad3_in_the_actor_objective_only():
    ablation = PRESETS["ablation"]
    source = {"AD3/AcrobotContinuous-v0": PRESETS["control"], "AD3/RobotArm5-v1": PRESETS["arm"]}
    assert set(ablation.tasks) == set(source) and len(ablation.grid()) == 24
    assert not set(ablation.seeds) & set(PRESETS["control"].seeds)  # fresh seeds: not those that chose the tasks
    for task, preset in source.items():
        assert ablation.updates[task] == preset.updates[task]
        for label in ("td3", "ad3"):  # rerun at the ablations' commit, with their own grids' settings
            assert run_settings(ablation, label, task) == run_settings(preset, label, task)
        own = run_settings(preset, "ad3", task)
        fixed, minimum = run_settings(ablation, "ad3-fixed", task), run_settings(ablation, "ad3-min", task)
        assert (fixed.pop("actor_objective"), fixed.pop("fixed_weight")) == ("fixed", 0.5)  # the one difference
        assert minimum.pop("actor_objective") == "min"
        assert fixed == own and minimum == own
    settings = run_settings(ablation, "ad3-min", "AD3/AcrobotContinuous-v0")
    model, _ = run.build_model("ad3-min", "AD3/AcrobotContinuous-v0", settings, seed=0)
    assert type(model).__name__ == "AD3" and model.actor_objective == "min"


def test_arm6_preset_is_the_arm_preset_five_times_longer():
    arm6, arm = PRESETS["arm6"], PRESETS["arm"]
    assert arm6.grid() == [(a, "AD3/RobotArm6-v1", seed) for a in PAPER_ALGORITHMS for seed in (0, 1, 2)]
    assert arm6.updates["AD3/RobotArm6-v1"] == 5 * arm.updates["AD3/RobotArm6-v1"] == 100_000
    for label in PAPER_ALGORITHMS:
        long, short = run_settings(arm6, label, "AD3/RobotArm6-v1"), run_settings(arm, label, "AD3/RobotArm6-v1")
        for key in ("n_timesteps", "updates"):
            long.pop(key), short.pop(key)
        assert long == short
    assert (arm6.eval_freq, arm6.eval_episodes, arm6.n_states) == (arm.eval_freq, arm.eval_episodes, arm.n_states)


def test_control_study_judges_faster_than_td3_against_td3_at_delay_1():
    """Hand-made scores: on Pendulum TD3 at delay 1 learns as fast as AD3 and UAD3 (so their lead over TD3 is the
    delay's), on Acrobot as slowly as TD3; Maze1 has no delay runs yet."""
    from benchmarks import control_study as cs

    def rows(task, levels):
        return [
            {"algorithm": a, "task": task, "seed": seed, "auc_return": level + seed, "final_return": level + seed}
            for a, level in levels.items()
            for seed in range(3)
        ]

    control = pd.DataFrame(
        rows(cs.PENDULUM, {"td3": -300, "ad3": -200, "uad3": -200})
        + rows(cs.ACROBOT, {"td3": -400, "ad3": -200, "uad3": -150})
        + rows(cs.MAZE1, {"td3": 20, "ad3": 40})
    )
    delayed = pd.DataFrame(rows(cs.PENDULUM, {"td3-delay1": -200}) + rows(cs.ACROBOT, {"td3-delay1": -400}))
    verdicts = {(r["task"], r["claim"]): r for r in cs.delay_rows(control, delayed)}
    assert len(verdicts) == 12
    auc = "UAD3 and AD3 above TD3 at policy delay 1 (AUC)"
    assert verdicts[(cs.PENDULUM, auc)]["verdict"] == "not established"
    assert verdicts[(cs.PENDULUM, "TD3 at policy delay 1 above TD3 at its own 2 (AUC)")]["verdict"] == "reproduced"
    assert verdicts[(cs.ACROBOT, auc)]["verdict"] == "reproduced"
    assert "UAD3 - TD3 (policy delay 1) +250.0" in verdicts[(cs.ACROBOT, auc)]["numbers"]
    assert (
        verdicts[(cs.ACROBOT, "TD3 at policy delay 1 above TD3 at its own 2 (final)")]["verdict"] == "not established"
    )
    assert verdicts[(cs.MAZE1, "AD3 above TD3 at policy delay 1 (AUC)")]["verdict"] == "pending"
    two = cs.delay_rows(control, delayed[~((delayed["task"] == cs.ACROBOT) & (delayed["seed"] == 2))])
    acrobot = {r["claim"]: r for r in two if r["task"] == cs.ACROBOT}[auc]
    assert acrobot["verdict"] == "reproduced (provisional)" and "2 seeds" in acrobot["numbers"]


def test_arm_study_scores_and_verdict_words(tmp_path):
    """Hand-made runs: UAD3 far above the rest, TD3 rising then falling; the words follow the intervals."""
    from benchmarks import arm_study

    folder = tmp_path / "arm" / "AD3_RobotArm6-v1"
    folder.mkdir(parents=True)
    updates = list(range(500, 4001, 500))
    level = {"ddpg": 10.0, "td3": 0.0, "ad3": 20.0, "uad3": 60.0, "uddpg": 12.0}
    for algorithm, base in level.items():
        for seed in range(3):
            if algorithm == "td3":  # up by 1 per evaluation to the middle, then down by 4
                returns = [base + min(k, 4) - (4 + 0.2 * seed) * max(k - 4, 0) for k in range(len(updates))]
            else:
                returns = [base + 0.5 * seed + (k % 2) for k in range(len(updates))]
            pd.DataFrame(
                {
                    "algorithm": algorithm,
                    "task": "AD3/RobotArm6-v1",
                    "seed": seed,
                    "update": updates,
                    "eval_return_mean": returns,
                }
            ).to_csv(folder / f"{algorithm}__seed{seed}.csv", index=False)
    scores = arm_study.arm_scores(tmp_path / "arm", ["AD3/RobotArm6-v1"], updates=4000)
    assert len(scores) == 15 and set(scores["sections"]) == {6}
    td3 = scores[scores["algorithm"] == "td3"]
    # the second half (updates 2,000-4,000): -4 per 500 updates after the peak at 2,500 -> steeply negative
    assert (td3["late_slope"] < -40).all()
    assert scores[scores["algorithm"] == "ad3"]["late_slope"].abs().max() < 5
    rows = {(r["claim"], r["sections"]): r for r in arm_study.verdict_rows(scores)}
    assert rows[("UAD3 best", "6")]["verdict"] == "reproduced"
    assert rows[("AD3 above zero and above DDPG", "6")]["verdict"] == "reproduced"
    assert rows[("TD3 diverges", "6")]["verdict"] == "reproduced"
    assert rows[("TD3 diverges", "7")]["verdict"] == "pending"
    assert arm_study.word([1, 0]) == "partly" and arm_study.word([1, -1]) == "contradicted"
    assert arm_study.word([0, 0]) == "not established"
    # UAD3 below AD3 on every seed: contradicted
    flipped = scores.copy()
    flipped.loc[flipped["algorithm"] == "uad3", "final_return"] = 15.0 + flipped["seed"]
    assert arm_study.claim_uad3_best(flipped)[0] == "contradicted"


def test_box_study_reads_provenance_and_measures_the_rerun(tmp_path):
    """Hand-made RobotArm2 runs: v0 made twice (the rerun 3 above the earlier runs for DDPG only, at another
    commit and CPU) and v1; the study names each side's commit and CPU and finds the one shift."""
    import json

    from benchmarks import arm_study

    updates = list(range(500, 20_001, 500))
    sides = {
        ("wide", "AD3/RobotArm2-v0"): ("a" * 40, "CPU one", 0.0),
        ("box_v0/wide", "AD3/RobotArm2-v0"): ("b" * 40, "CPU two", 3.0),
        ("arm", "AD3/RobotArm2-v1"): ("b" * 40, "CPU two", 10.0),
    }
    for (preset, task), (commit, cpu, lift) in sides.items():
        folder = tmp_path / preset / run.task_slug(task)
        folder.mkdir(parents=True)
        for algorithm in PAPER_ALGORITHMS:
            for seed in range(3):
                level = 50.0 + seed + (lift if algorithm == "ddpg" or preset == "arm" else 0.0)
                pd.DataFrame(
                    {"algorithm": algorithm, "task": task, "seed": seed, "update": updates, "eval_return_mean": level}
                ).to_csv(folder / f"{algorithm}__seed{seed}.csv", index=False)
                meta = {"git_commit": commit, "diff": None, "machine": {"cpu": cpu}}
                (folder / f"{algorithm}__seed{seed}.json").write_text(json.dumps(meta))
    text = "\n".join(arm_study.box_study(tmp_path, tmp_path))
    assert "`box_v0/wide`, `bbbbbbb` on `CPU two`" in text and "earlier `wide`, `aaaaaaa` on `CPU one`" in text
    shifts = {line.split(" | ")[0].strip("| "): line for line in text.splitlines() if line.startswith("| ")}
    # seeds 50, 51, 52 on both sides: the shift of 3 is outside Welch's +/-2.27 (t(0.975, 4) sqrt(2/3)), 0 is not
    assert "| +3.0 [+0.7, +5.3] | moved |" in shifts["DDPG"]
    assert "| +0.0 [-2.3, +2.3] | not established |" in shifts["TD3"]
    assert "v1 (side 0.2)" in text and (tmp_path / "box_scores.csv").exists()


def test_the_smoke_test_preset_writes_outside_the_repository(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(run, "SCRATCH_OUT", tmp_path / "scratch")
    assert run.main(["--preset", "tiny", "--list"]) == 0
    assert run.main(["--preset", "tiny", "--algorithms", "td3", "--seeds", "0", "--updates", "100"]) == 0
    assert "results in " + str(tmp_path / "scratch") in capsys.readouterr().out
    assert run.run_path(tmp_path / "scratch", "tiny", "td3", "Pendulum-v1", 0).exists()
    assert not (run.DEFAULT_OUT / "tiny").exists()


def _control_run(folder, algorithm, task, seed, updates, **columns):
    """A hand-made run's CSV: ``columns`` maps a column to its values, one per evaluation."""
    folder.mkdir(parents=True, exist_ok=True)
    frame = pd.DataFrame({"algorithm": algorithm, "task": task, "seed": seed, "update": updates, **columns})
    frame.to_csv(folder / f"{algorithm}__seed{seed}.csv", index=False)


def test_control_study_flag_counts_value_convergence_and_words(tmp_path):
    """MountainCar: AD3 reaches the flag in 2 seeds of 3, the others never; Pendulum: every estimate settles on its
    truth except TD3's, which keeps drifting; a run short of the budget is left out."""
    from benchmarks import control_study as cs

    updates = list(range(500, 4001, 500))
    k = np.arange(len(updates))
    car, pendulum = tmp_path / "control" / "MountainCarContinuous-v0", tmp_path / "control" / "Pendulum-v1"
    for algorithm in ("ddpg", "td3", "ad3", "uad3", "uddpg"):
        for seed in range(3):
            reached = np.where(k >= 3 + seed, 0.4, 0.0) if algorithm == "ad3" and seed < 2 else np.zeros(len(k))
            _control_run(
                car,
                algorithm,
                cs.MOUNTAINCAR,
                seed,
                updates,
                eval_return_mean=-20 + 100 * reached,
                eval_terminated=reached,
            )
            truth = -50.0 + 0 * k
            estimate = truth + ((8.0 + 0.02 * seed) * k if algorithm == "td3" else 20.0 * 0.3**k + 0.1 * seed)
            value = {
                f"{p}{c}": v
                for p in ("iid_", "visited_")
                for c, v in (("q_estimate", estimate), ("q_true", truth), ("bias", estimate - truth))
            }
            _control_run(
                pendulum,
                algorithm,
                cs.PENDULUM,
                seed,
                updates,
                bias=estimate - truth,
                q_estimate=estimate,
                q_true=truth,
                bias_min=0.0,
                eval_return_mean=(-100.0 if algorithm == "ddpg" else -50.0) + k + seed,
                **value,
            )
    _control_run(car, "ddpg", cs.MOUNTAINCAR, 3, updates[:4], eval_return_mean=0.0 * k[:4], eval_terminated=k[:4])
    scores = cs.control_scores(tmp_path / "control", {cs.MOUNTAINCAR: 4000, cs.PENDULUM: 4000})
    assert len(scores) == 30  # DDPG's seed 3 stopped at 2,000 updates
    ad3 = scores[(scores["task"] == cs.MOUNTAINCAR) & (scores["algorithm"] == "ad3")].sort_values("seed")
    assert ad3["flag_ever"].tolist() == [True, True, False]
    assert ad3["flag_first_update"].tolist()[:2] == [2000.0, 2500.0]
    table = "\n".join(cs.flag_table(scores))
    assert "| AD3 | 2 of 3 | 2,000, 2,500 |" in table and "| DDPG | 0 of 3 | - |" in table
    assert "No algorithm" not in table
    # DDPG on Pendulum: -100 + k + seed, best at the last evaluation, final the mean of the last 3
    seeds = "\n".join(cs.seed_table(scores, cs.PENDULUM))
    assert "| DDPG | -93.0 / -94.0 | -92.0 / -93.0 | -91.0 / -92.0 |" in seeds
    assert scores[scores["task"] == cs.PENDULUM]["best_update"].eq(4000).all()
    assert ad3["best_update"].tolist() == [2000.0, 2500.0, 500.0]  # the first of equal bests
    none = scores.assign(flag_ever=False)
    assert "No algorithm's greedy policy ever reached the flag" in "\n".join(cs.flag_table(none))
    rows = {(r["claim"], r["task"]): r for r in cs.verdict_rows(scores)}
    # TD3's estimate drifts by 8 per evaluation over a final level near -4: neither settled nor met
    assert rows[("Pendulum's value estimates converge (settle)", cs.PENDULUM)]["verdict"] == "contradicted"
    truth_claim = next(c for c in rows if c[0].startswith("... to their Monte-Carlo truth"))
    assert rows[truth_claim]["verdict"] == "contradicted"
    on_pendulum = scores[scores["task"] == cs.PENDULUM]
    others = on_pendulum[on_pendulum["algorithm"] != "td3"]
    assert (others["iid_error"] < 0.01).all() and (others["visited_drift"] < 0.05).all()
    # with TD3's estimate settled too, both parts of Fig. 7(c) hold
    fixed = on_pendulum.copy()
    for column in ("iid_drift", "visited_drift", "iid_error", "visited_error"):
        fixed.loc[fixed["algorithm"] == "td3", column] = others[column].to_numpy()[:3]
    assert cs.settle_claim(fixed)[0] == "reproduced" and cs.match_claim(fixed)[0] == "reproduced"
    # every algorithm but DDPG at -50 + k on Pendulum: UAD3 and AD3 beat DDPG, not TD3
    assert rows[("UAD3 and AD3 beat DDPG and TD3", cs.PENDULUM)]["verdict"] == "partly"
    assert rows[("UAD3 beats UDDPG", cs.PENDULUM)]["verdict"] == "not established"
    assert rows[("UAD3 and AD3 converge faster than DDPG and TD3", cs.PENDULUM)]["verdict"] == "partly"
    assert rows[("AD3 converges faster than DDPG and TD3", cs.MAZE1)]["verdict"] == "pending"
    # the paper's "UAD3 is even better than UDDPG in ... speed ... and stability": equal curves, not established
    assert rows[("UAD3 converges faster than UDDPG", cs.PENDULUM)]["verdict"] == "not established"
    assert rows[("UAD3 converges more stably than UDDPG", cs.PENDULUM)]["verdict"] == "not established"
    # MountainCar's return verdicts say how many seeds reached the flag
    car_claim = rows[("UAD3 and AD3 beat DDPG and TD3", cs.MOUNTAINCAR)]["numbers"]
    assert "seeds that ever reached the flag: DDPG 0, TD3 0, AD3 2, UAD3 0, UDDPG 0" in car_claim
    assert "action cost alone" in cs.verdict_rows(none, (cs.MOUNTAINCAR,))[0]["numbers"]
    # a flag never measured is not a flag never reached
    unmeasured = scores.assign(flag_ever=np.nan, final_terminated=np.nan, flag_first_update=np.nan)
    assert "did not record" in "\n".join(cs.flag_table(unmeasured))
    half = scores.copy()
    car_runs = half["task"] == cs.MOUNTAINCAR
    half.loc[car_runs & (half["algorithm"] == "td3"), "flag_ever"] = np.nan
    half.loc[car_runs & (half["algorithm"] == "ad3") & (half["seed"] == 2), "flag_ever"] = np.nan
    assert "| TD3 | not measured (3 runs) |" in "\n".join(cs.flag_table(half))
    assert "| AD3 | 2 of 2 (1 more not measured) |" in "\n".join(cs.flag_table(half))
    # a task with a seed missing gets its verdicts marked provisional
    short = scores[~((scores["algorithm"] == "uddpg") & (scores["seed"] == 2))]
    row = {(r["claim"], r["task"]): r for r in cs.verdict_rows(short)}[("UAD3 beats UDDPG", cs.PENDULUM)]
    assert row["verdict"] == "not established (provisional)" and "UDDPG 2" in row["numbers"]


def test_cartpole_preset_is_table1_as_given():
    """The CartPole slice of Table 1: 100,000 updates, a full 50,000-transition memory before learning, Max_EPS 500
    (training), 100 test episodes and 10,000 value states every 500 updates, the YAMLs' networks."""
    preset, task = PRESETS["cartpole"], "AD3/CartPoleContinuous-v0"
    assert preset.grid() == [(a, task, s) for a in ("ddpg", "td3", "ad3", "uad3", "uddpg") for s in (0, 1, 2)]
    assert (preset.eval_freq, preset.eval_episodes, preset.n_states) == (500, 100, 10_000)
    assert preset.truth_every % preset.eval_freq == 0
    for algorithm in ("ad3", "td3"):
        settings = run_settings(preset, algorithm, task)
        assert settings["learning_starts"] == settings["buffer_size"] == 50_000
        assert settings["n_timesteps"] == 150_000 and settings["env_kwargs"]["max_episode_steps"] == 500
        assert settings["policy_kwargs"]["net_arch"] == [400, 300]
    assert run_settings(preset, "uad3", task)["n_timesteps"] == 100_000 * 200
    assert run.default_checkpoint_every(preset) > 0


def test_truth_every_measures_the_truth_at_its_multiples_only(tmp_path):
    """With ``truth_every`` = 2 evaluations, the estimates come at every evaluation and the Monte-Carlo truth (and
    the bias) at every other one, on all three state sets; the final bias averages the measured ones."""
    overrides = {"updates": {"Pendulum-v1": 400}, "truth_every": 200}
    run.execute("tiny", "td3", "Pendulum-v1", 0, str(tmp_path), overrides=overrides, allow_dirty=True)
    frame = pd.read_csv(run.run_path(tmp_path, "tiny", "td3", "Pendulum-v1", 0))
    assert frame["update"].tolist() == [100, 200, 300, 400]
    measured = frame["update"] % 200 == 0
    for prefix in ("", "iid_", "visited_"):
        assert frame[f"{prefix}q_estimate"].notna().all()
        assert frame.loc[measured, f"{prefix}q_true"].notna().all()
        assert frame.loc[~measured, [f"{prefix}q_true", f"{prefix}bias"]].isna().all().all()
    scores = plots.run_scores(frame)
    assert scores["final_bias"].iloc[0] == pytest.approx(frame.loc[measured, "bias"].mean())
    with pytest.raises(ValueError, match="multiple of eval_freq"):
        from sb3_ad3.common.callbacks import OverestimationCallback

        OverestimationCallback(eval_freq=100, truth_every=150)


def test_transitions_per_run_count_what_each_kind_is_given():
    from benchmarks.presets import transitions_per_run

    control = PRESETS["control"]
    assert transitions_per_run(control, "td3", "Pendulum-v1") == ("env", 21_000)  # 1,000 before learning
    assert transitions_per_run(control, "uad3", "Pendulum-v1") == ("model", 200 * 20_000)
    assert transitions_per_run(PRESETS["cartpole"], "ad3", "AD3/CartPoleContinuous-v0") == ("env", 150_000)


def test_cartpole_study_reads_the_same_runs_at_every_budget(tmp_path):
    """UAD3 leads early and falls behind late, so "UAD3 and AD3 converge faster" (AUC up to the cut) is decided
    differently at 10,000 and at 100,000 updates from the very same runs; the value estimates settle on their truth,
    measured every 2,500 updates only; the control column is pending without control runs."""
    from benchmarks import cartpole_study as study
    from benchmarks import control_study as cs

    updates = np.arange(500, 100_001, 500)
    folder = tmp_path / "cartpole" / "AD3_CartPoleContinuous-v0"
    for algorithm in ("ddpg", "td3", "ad3", "uad3", "uddpg"):
        for seed in range(3):
            if algorithm == "uad3":
                returns = np.where(updates <= 20_000, 900.0, 100.0) + seed
            else:
                returns = 300.0 + 0 * updates + seed + (50 if algorithm == "ad3" else 0)
            truth = np.where(updates % 2_500 == 0, 8.0, np.nan)
            estimate = 8.0 + 2.0 * 0.9 ** (updates / 500) + 0.01 * seed
            value = {
                f"{p}{c}": v
                for p in ("iid_", "visited_")
                for c, v in (("q_estimate", estimate), ("q_true", truth), ("bias", estimate - truth))
            }
            _control_run(
                folder,
                algorithm,
                cs.CARTPOLE,
                seed,
                updates,
                eval_return_mean=returns,
                bias=estimate - truth,
                q_estimate=estimate,
                q_true=truth,
                bias_min=0.0,
                info_average_velocity=0.5 + 0 * updates,
                info_distance=1.0 + 0 * updates,
                **value,
            )
    table, columns, scores = study.budget_table(tmp_path)
    assert sorted(set(scores["cut"])) == list(study.CUTS) and (scores.groupby("cut").size() == 15).all()
    faster = next(r for r in table if r["claim"] == "UAD3 and AD3 converge faster than DDPG and TD3")
    assert faster["10k (Table 1's runs)"] == "reproduced"  # UAD3 at 900, AD3 50 above the baselines
    assert faster["100k (Table 1's runs)"] == "contradicted"  # UAD3's AUC over 100k: 0.2 * 900 + 0.8 * 100 = 260
    assert faster["30k (control: 1,000-transition start)"] == "pending"
    settle = next(r for r in table if r["claim"].startswith("CartPole's value estimates converge"))
    assert settle["100k (Table 1's runs)"] == "reproduced"
    assert "30k (control: 1,000-transition start)" in columns  # the control grid's column, judged apart
    from benchmarks import budgets

    effects = budgets.effects(table, columns)
    assert effects[(0, "10k (Table 1's runs)")].startswith("+")  # the point differences under each word
    figure = budgets.words_figure(table, tmp_path, "cartpole_budgets.png", "title", effects)
    assert figure == "cartpole_budgets.png" and (tmp_path / "cartpole_budgets.png").stat().st_size > 0
    # one return range for every column: the lowest and highest evaluation of the task over every run
    assert study.task_ranges(tmp_path) == {cs.CARTPOLE: (100.0, 902.0)}
    # re-draws of the seeds are seeded: the same counts on every call; two identical columns move no word
    at = scores[scores["cut"] == 30_000].drop(columns="cut")
    moves = study.redraw_moves(at, 3, reps=4)
    assert (moves == study.redraw_moves(at, 3, reps=4)).all() and ((moves >= 0) & (moves <= len(table))).all()
    assert study.moved(table, "10k (Table 1's runs)", "10k (Table 1's runs)") == 0
    assert study.moved(table, "10k (Table 1's runs)", "100k (Table 1's runs)") >= 1


def test_effect_sizes_read_from_a_claims_numbers():
    from benchmarks import budgets

    numbers = "AUC: UAD3 1.09e+03; UAD3 - DDPG +528.0 [+427.3, +619.0]; AD3 - TD3 +62.6 [-30.1, +155.3]"
    assert budgets.effect(numbers) == "+528.0, +62.6"
    assert budgets.effect("closest: UDDPG; vs DDPG +16.5 [+11.8, +19.9]; vs UDDPG -2.2 [-10.0, +3.8]") == "+16.5, -2.2"
    assert budgets.effect("drift (below 0.10): IID: DDPG 0.18 [0.12, 0.25], TD3 0.12 [0.01, 0.30]") == "+0.12 to +0.18"
    assert budgets.effect("TD3's late slope +20.26 [+16.53, +22.81]; TD3 final +34.8 [+29.2, +38.0]") == "+20.3"
    assert budgets.effect("runs not finished") == ""


def test_learning_curves_draw_every_seed_within_the_measured_range(tmp_path):
    """Acrobot's returns cannot go below -500: a +/- std band of runs at -500 and -100 would; seed lines do not."""
    import matplotlib.pyplot as plt

    updates = np.arange(500, 5_001, 500)
    frame = pd.concat(
        pd.DataFrame({"algorithm": "td3", "task": "T", "seed": seed, "update": updates, "eval_return_mean": level})
        for seed, level in enumerate((-500.0, -500.0, -100.0))
    )
    fig, ax = plt.subplots()
    plots.seed_lines(ax, frame, "eval_return_mean", "td3")
    lows = [line.get_ydata().min() for line in ax.get_lines()]
    assert len(ax.get_lines()) == 4 and min(lows) >= -500.0  # three seeds and their mean
    assert not ax.collections  # no band
    plt.close(fig)


def test_divergence_measure_is_a_drop_beyond_the_runs_noise_and_a_share_of_its_climb():
    from benchmarks import budgets

    assert plots.LAST == 3  # start, best and final below: means of three consecutive evaluations
    held = budgets.run_divergence([0, 0, 0, 6, 10, 9, 10, 9, 10, 9.5])
    assert (held["start"], held["best"], held["final"]) == (0.0, pytest.approx(29 / 3), pytest.approx(9.5))
    assert held["drop"] == pytest.approx((29 / 3 - 9.5) / (29 / 3)) and not held["diverged"]
    # successive differences 0, 0, 40, 40, 10, 10, 10, 10, 5: noise 1.4826 * 10 / sqrt(2)
    fell = budgets.run_divergence([-100, -100, -100, -60, -20, -30, -40, -50, -60, -55])
    assert fell["noise"] == pytest.approx(1.4826 * 10 / np.sqrt(2))
    assert fell["best"] == pytest.approx(-30.0) and fell["drop"] == pytest.approx(25.0 / 70.0)
    assert fell["sds"] > fell["threshold"] and fell["diverged"]
    # a climb of 14 and a fall of 4 with an evaluation noise of 2.1: a third of the climb, but 2.2 noise deviations,
    # within the 2.47 a flat plateau of 60 evaluations exceeds in 5% of cases
    jitter = np.array([1.0, -1.0] * 10)
    noisy_fall = budgets.run_divergence(np.concatenate([jitter, 14 + jitter, 10 + jitter]))
    assert noisy_fall["drop"] > budgets.DIVERGENCE_DROP and not noisy_fall["diverged"]
    flat = budgets.run_divergence([5.0, 5.0, 5.0])
    assert np.isnan(flat["drop"]) and not flat["diverged"]
    # a flat run of 200 noisy evaluations: its best window is a noise spike above its start, not a climb
    noisy = budgets.run_divergence(np.random.default_rng(0).normal(-30.0, 2.0, 200))
    assert noisy["best"] - noisy["final"] > 0 and np.isnan(noisy["drop"]) and not noisy["diverged"]
    with pytest.raises(ValueError, match="no evaluation"):
        budgets.run_divergence([])


def test_divergence_rows_read_a_run_only_at_cuts_it_was_evaluated_at():
    from benchmarks import budgets

    def run(seed, last):
        updates = np.arange(500, last + 1, 500)
        returns = np.where(updates <= 5_000, updates / 50.0, 100.0 - (updates - 5_000) / 100.0)  # up to 100, then down
        columns = {"algorithm": "td3", "task": "T", "seed": seed, "update": updates, "eval_return_mean": returns}
        return pd.DataFrame(columns)

    frame = pd.concat([run(0, 10_000), run(1, 6_000)])
    rows = budgets.divergence_rows(frame, "T", (5_000, 10_000), ["td3", "ad3"])
    td3, ad3 = rows
    assert td3["5k"].startswith("0 of 2") and td3["10k"].startswith("1 of 1")  # seed 1 stops before 10,000
    # best window (90 + 100 + 95) / 3 from a start of 20, final (60 + 55 + 50) / 3: 40 / 75 of the climb; the noise
    # 1.4826 x 5 / sqrt(2) (the median successive difference is 5), the drop 7.6 of it
    assert "(53%, 7.6 SD)" in td3["10k"]
    assert ad3 == {"algorithm": "AD3", "5k": "no runs", "10k": "no runs"}
    assert budgets.reaches(run(0, 10_000), 10_000) and not budgets.reaches(run(0, 10_000), 10_250)


def test_arm6_study_reads_the_long_runs_at_every_budget(tmp_path):
    """TD3 climbs to 50,000 updates and falls after: "TD3 diverges" is "not established at this budget" at 20,000
    and 50,000, and reproduced at 100,000, where its runs count as diverged by the measure; the arm grid's column
    is judged from its own folder (pending here)."""
    from benchmarks import arm6_study as study
    from benchmarks import budgets

    updates = np.arange(500, 100_001, 500)
    folder = tmp_path / "arm6" / "AD3_RobotArm6-v1"
    levels = {"ddpg": -30.0, "ad3": 10.0, "uad3": 40.0, "uddpg": 0.0}
    for algorithm in PAPER_ALGORITHMS:
        for seed in range(3):
            if algorithm == "td3":
                fall = (updates - 50_000) / 250 * (1 + 0.01 * seed)
                returns = np.where(updates <= 50_000, -80.0 + updates / 500, 20.0 - fall) + seed
            else:
                returns = levels[algorithm] + 0 * updates + seed + np.where(updates <= 1_000, -60.0, 0.0)
            _control_run(folder, algorithm, "AD3/RobotArm6-v1", seed, updates, eval_return_mean=returns)
    table, columns, scores = study.budget_table(tmp_path)
    assert sorted(set(scores["cut"])) == list(study.CUTS) and (scores.groupby("cut").size() == 15).all()
    diverges = next(r for r in table if r["claim"] == "TD3 diverges")
    assert diverges["20k (arm6 runs)"] == diverges["50k (arm6 runs)"] == "not established at this budget"
    assert diverges["100k (arm6 runs)"] == "reproduced"
    assert diverges[study.ARM_COLUMN] == "pending"
    numbers = {r["claim"]: r["numbers"] for r in columns["100k (arm6 runs)"]}["TD3 diverges"]
    assert "TD3's late slope -40.40" in numbers  # -1 per 250 updates (1%, 2% more for seeds 1, 2): -40.4 per 10,000
    best = next(r for r in table if r["claim"] == "UAD3 best")
    assert best["100k (arm6 runs)"] == "reproduced"  # 40 above every other algorithm's level
    above = next(r for r in table if r["claim"] == "AD3 above zero and above DDPG")
    assert above["50k (arm6 runs)"] == "reproduced"
    frame = plots.load_results([tmp_path / "arm6"])
    divergence = budgets.divergence_rows(frame, "AD3/RobotArm6-v1", study.CUTS, PAPER_ALGORITHMS)
    rows = {r["algorithm"]: r for r in divergence}
    assert rows["TD3"]["100k"].startswith("3 of 3") and rows["TD3"]["50k"].startswith("0 of 3")
    assert rows["AD3"]["100k"].startswith("0 of 3")
    assert study.main(["--results", str(tmp_path), "--out", str(tmp_path / "out")]) == 0
    text = (tmp_path / "out" / "budgets.md").read_text()
    assert "TD3 diverges" in text
    # UAD3's finals are 40, 41, 42 at every cut; no arm-grid runs, so its column is empty and not compared
    assert "| UAD3 | 41.0 +/- 1.0 | 41.0 +/- 1.0 | 41.0 +/- 1.0 | - |" in text
    assert "The two 20,000-update columns are compared once both are in." in text


def test_arm6_study_says_which_claims_the_two_20k_columns_word_differently():
    from benchmarks import arm6_study as study

    ours, arm = study.column(20_000), study.ARM_COLUMN
    table = [
        {"claim": "UAD3 best", ours: "partly", arm: "partly"},
        {"claim": "AD3 above zero and above DDPG", ours: "reproduced", arm: "partly"},
    ]
    assert study.same_words(table) == (
        "The two 20,000-update columns give the same word for 1 of 2 claims; they differ for AD3 above zero and "
        "above DDPG (reproduced here, partly in the arm grid)."
    )
    assert study.same_words(table[:1]).endswith("for 1 of 1 claims.")


def test_arm6_study_checks_the_20k_cut_against_the_arm_grids_runs(tmp_path):
    """The arm grid's TD3 run is the arm6 run cut at 20,000 updates, but for the timesteps count at its end (one
    collection step fewer): the same numbers; its DDPG run differs in one return at 1,000 updates; its AD3 run is
    another run; no UAD3 twin."""
    from benchmarks import arm6_study as study

    updates = np.arange(500, 100_001, 500)
    long, short = tmp_path / "arm6" / "AD3_RobotArm6-v1", tmp_path / "arm" / "AD3_RobotArm6-v1"
    for algorithm in ("td3", "ddpg", "uad3", "ad3"):
        returns = np.sin(updates / 3_000.0) + 0.1 * len(algorithm)
        _control_run(
            long,
            algorithm,
            "AD3/RobotArm6-v1",
            0,
            updates,
            eval_return_mean=returns,
            q_estimate=returns / 2,
            timesteps=updates + 1_001,
            wall_s=updates / 10.0,
        )
        cut = updates <= 20_000
        twin_returns = returns[cut] + np.where(updates[cut] == 1_000, 0.5 * (algorithm == "ddpg"), 0.0)
        twin_returns = twin_returns + 2.0 * (algorithm == "ad3")  # another run: every return apart
        timesteps = np.where(updates[cut] == 20_000, 21_000, updates[cut] + 1_001)
        if algorithm != "uad3":
            _control_run(
                short,
                algorithm,
                "AD3/RobotArm6-v1",
                0,
                updates[cut],
                eval_return_mean=twin_returns,
                q_estimate=returns[cut] / 2 + 1.0 * (algorithm == "ad3"),
                timesteps=timesteps,
                wall_s=updates[cut] / 7.0,
            )
    rows, unmatched = study.arm_grid_agreement(tmp_path)
    verdict = {r["algorithm"]: r["the same as the arm grid's run"] for r in rows}
    assert verdict["TD3"].startswith("the same numbers")
    assert verdict["DDPG"] == (
        "differs in eval_return_mean at 1 evaluation(s): 1,000 (-0.5); timesteps at 1 evaluation(s): 20,000 (+1)"
    )
    assert verdict["UAD3"] == "no arm-grid run"
    # a different run (three columns apart) is summed up: where it starts and how far its returns are
    assert verdict["AD3"] == "differs in 3 columns from 500 updates on (returns at 40 of 40 evaluations, by up to 2)"
    assert {r["evaluations"] for r in rows} == {"40"} and unmatched == []


def test_ablation_study_judges_ad3_against_its_ablations_on_hand_made_runs(tmp_path):
    """Acrobot: AD3 above both ablations, which are level with TD3; AD3's IID bias closer to 0 than lambda-fixed's
    (0.5 against 3.0), level with the min actor's (|-0.8|, |-0.5|, |-0.2|); RobotArm5: one seed of the min ablation
    missing (pending)."""
    from benchmarks import ablation_study as study

    preset = PRESETS["ablation"]
    updates = np.arange(500, 20_001, 500)
    levels = {"td3": -450.0, "ad3": -150.0, "ad3-fixed": -450.0, "ad3-min": -445.0}
    iid = {"td3": 2.0, "ad3": 0.5, "ad3-fixed": 3.0, "ad3-min": -0.5}
    for task in preset.tasks:
        folder = tmp_path / "ablation" / task.replace("/", "_")
        for algorithm, level in levels.items():
            for seed in preset.seeds:
                if task == "AD3/RobotArm5-v1" and algorithm == "ad3-min" and seed != 3:
                    continue
                _control_run(
                    folder,
                    algorithm,
                    task,
                    seed,
                    updates,
                    eval_return_mean=level + (20 * (seed - 4) if algorithm in study.ABLATIONS else seed) + 0 * updates,
                    iid_bias=iid[algorithm]
                    + (0.3 * (seed - 4) if algorithm == "ad3-min" else 0.01 * seed)
                    + 0 * updates,
                    visited_bias=1.0 + 0.01 * seed + 0 * updates,
                    bias=0.0 * updates,
                    q_estimate=0.0 * updates,
                    q_true=0.0 * updates,
                    bias_min=0.0 * updates,
                    lambda_mean=(0.5 if algorithm == "ad3" else np.nan) + 0 * updates,
                    wall_s=updates / (40.0 if algorithm == "ad3" else 60.0),
                )
    scores = study.ablation_scores(tmp_path / "ablation", preset.updates)
    assert len(scores) == 4 * 3 + 3 * 3 + 1
    rows = {(r["task"], r["question"]): r for r in study.verdict_rows(scores, preset.tasks)}
    acrobot = "AD3/AcrobotContinuous-v0"
    fixed, minimum = plots.LABELS["ad3-fixed"], plots.LABELS["ad3-min"]
    assert rows[(acrobot, f"AD3 above {fixed} (final)")]["verdict"] == "reproduced"
    assert rows[(acrobot, f"AD3 above {minimum} (AUC)")]["verdict"] == "reproduced"
    assert rows[(acrobot, f"{fixed} above TD3 (final)")]["verdict"] == "not established"  # level, seeds 20 apart
    assert rows[(acrobot, f"AD3's bias closer to 0 than {fixed}'s (IID states)")]["verdict"] == "reproduced"
    assert rows[(acrobot, f"AD3's bias closer to 0 than {minimum}'s (IID states)")]["verdict"] == "not established"
    assert rows[(acrobot, f"AD3's bias closer to 0 than {minimum}'s (visited states)")]["verdict"] == "not established"
    assert rows[(acrobot, "AD3 above TD3 (final; fresh seeds)")]["verdict"] == "reproduced"
    assert rows[(acrobot, "AD3's bias closer to 0 than TD3's (IID states; fresh seeds)")]["verdict"] == "reproduced"
    assert (
        rows[(acrobot, "AD3's bias closer to 0 than TD3's (visited states; fresh seeds)")]["verdict"]
        == "not established"
    )
    assert rows[("AD3/RobotArm5-v1", f"AD3 above {fixed} (final)")]["verdict"] == "pending"
    cost = {(r["task"], r["algorithm"]): r for r in study.cost_rows(scores, preset.tasks)}
    assert cost[(acrobot, "AD3")]["wall s"] == "500" and cost[(acrobot, "AD3")]["lambda"] == "0.50"
    assert cost[(acrobot, fixed)]["wall s"] == "333" and cost[("AD3/RobotArm5-v1", minimum)]["runs"] == "1"
    assert study.main(["--results", str(tmp_path), "--out", str(tmp_path / "out")]) == 0
    text = (tmp_path / "out" / "verdicts.md").read_text()
    assert "lambda fixed at 0.5" in text
    assert "|bias|" not in text and "abs(bias): AD3 - TD3" in text  # a bare | would split the table's rows
    assert "| AD3/AcrobotContinuous-v0 | 3 | 0.50 | 0.50 | 0.50 | 0.50 | not recorded by these runs |" in text
    assert (tmp_path / "out" / "ablation.png").stat().st_size > 0
