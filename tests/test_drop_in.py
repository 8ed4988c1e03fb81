"""The drop-in benchmark's script on a tiny budget (no learning-quality checks here)."""

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import drop_in, plots


def test_one_run_uses_the_same_call_for_both(tmp_path):
    """Both algorithms come from ``cls("MlpPolicy", env, action_noise=..., seed=k)``: the generic defaults agree."""
    results = [drop_in.run_one(a, "Pendulum-v1", 0, 200, 100, 1, str(tmp_path)) for a in ("td3", "ad3")]
    assert [r["algorithm"] for r in results] == ["td3", "ad3"]
    frames = {a: pd.read_csv(tmp_path / "Pendulum-v1" / f"{a}__seed0.csv") for a in ("td3", "ad3")}
    for frame in frames.values():
        assert frame["timesteps"].tolist() == [100, 200]
        assert frame["eval_return_mean"].notna().all()
    meta = {a: json.loads((tmp_path / "Pendulum-v1" / f"{a}__seed0.json").read_text()) for a in ("td3", "ad3")}
    for key in ("gamma", "tau", "batch_size", "learning_rate", "buffer_size", "learning_starts", "train_freq"):
        assert meta["td3"]["hyperparameters"][key] == meta["ad3"]["hyperparameters"][key], key
    delays = [meta[a]["hyperparameters"]["policy_delay"] for a in ("td3", "ad3")]
    assert delays == ["2", "1"]  # AD3's own: the actor every update
    assert meta["ad3"]["noise_std"] == drop_in.NOISE_STD


def write_run(out, task, algorithm, seed, finals):
    path = out / task / f"{algorithm}__seed{seed}.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(
        {
            "algorithm": algorithm,
            "task": task,
            "seed": seed,
            "timesteps": [100, 200],
            "eval_return_mean": finals,
            "eval_return_std": 0.0,
            "eval_length_mean": 10.0,
            "wall_s": [5.0, 10.0 + seed],
        }
    ).to_csv(path, index=False)


def test_summary_compares_the_last_evaluations(tmp_path):
    for seed, (td3, ad3) in enumerate([(10.0, 30.0), (20.0, 40.0), (30.0, 50.0)]):
        write_run(tmp_path, "T-v0", "td3", seed, [0.0, td3])
        write_run(tmp_path, "T-v0", "ad3", seed, [-100.0, ad3])  # the first evaluation does not count
    lines = drop_in.summary(tmp_path).splitlines()
    assert len(lines) == 3
    cells = [c.strip() for c in lines[2].strip("|").split("|")]
    assert cells[0] == "T-v0"
    assert cells[1] == "20.0 +/- 10.0 (3 seeds)" and cells[2] == "40.0 +/- 10.0 (3 seeds)"
    stats = plots.pair_intervals(np.array([[30.0], [40.0], [50.0]]), np.array([[10.0], [20.0], [30.0]]))
    assert cells[3].startswith("+20.0 [") and f"{stats['difference'][1]:+.1f}" in cells[3]
    # P(AD3 > TD3): 8 of the 9 pairs won, the tie 30 = 30 counts half
    assert stats["p_improve"][0] == pytest.approx(8.5 / 9) and cells[4].startswith("0.94 (permutation p = ")
    assert cells[5] == "11 / 11"  # mean wall seconds of the runs' last rows
    assert drop_in.learning_curves(tmp_path).exists()


def test_cli_refuses_bad_settings(tmp_path, capsys):
    with pytest.raises(SystemExit):
        drop_in.main(["--steps", "1000", "--eval-every", "300", "--out", str(tmp_path)])
    assert "multiple of --eval-every" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        drop_in.main(["--algorithms", "td3,sac", "--out", str(tmp_path)])
    assert "unknown algorithm" in capsys.readouterr().err
