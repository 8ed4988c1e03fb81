"""The main job (`python -m sb3_ad3`) trains, evaluates, saves, and says where, in words a TD3 user knows."""

import re

from sb3_ad3 import AD3
from sb3_ad3.__main__ import main


def test_main_job_reports_return_and_saved_path(tmp_path, capsys):
    path = tmp_path / "model"
    main(["--timesteps", "1100", "--eval-episodes", "1", "--save-path", str(path), "--no-progress-bar"])
    out = capsys.readouterr().out
    assert "(1 torch thread(s), seed 0)" in out
    # the evaluation says how long its episodes are (gymnasium's Pendulum-v1: 200 steps)
    assert re.search(r"Mean return over 1 episodes of at most 200 steps \(the env's own limit\): -?\d+\.\d", out)
    assert f"Model saved to {path}.zip" in out
    assert re.search(r"Weight lambda\(s\) at the end \(the actor ascends \(1 - lambda\) Q1 \+ lambda Q2 \[eq\. 6\]\), "
                     r"over \d+ replay states: mean 0\.\d+", out)
    frequency = re.search(r"In (\d+\.\d)% of all (\d+) updates the weight moved towards the smaller critic "
                          r"\(the pessimistic choice, as TD3's min\), in the rest towards the larger \[Sign = \+1 in "
                          r"eq\. 8\]", out)
    assert frequency and 0 <= float(frequency.group(1)) <= 100
    assert "Sign (eq. 8) was" not in out  # the paper's jargon only in brackets
    model = AD3.load(path)
    assert model.num_timesteps == 1100 and model._n_updates == int(frequency.group(2)) > 0
