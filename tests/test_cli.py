"""The main job (`python -m sb3_ad3`) trains, evaluates, saves, and says where."""

import re

from sb3_ad3 import AD3
from sb3_ad3.__main__ import main


def test_main_job_reports_return_and_saved_path(tmp_path, capsys):
    path = tmp_path / "model"
    main(["--timesteps", "1100", "--eval-episodes", "1", "--save-path", str(path), "--no-progress-bar"])
    out = capsys.readouterr().out
    assert re.search(r"Mean return over 1 episodes: -?\d+\.\d", out)
    assert f"Model saved to {path}.zip" in out
    assert re.search(r"Weight lambda\(s\) at the end, over \d+ replay states: mean 0\.\d+", out)
    assert re.search(r"was \+1 in \d+\.\d% of all \d+ updates", out)
    model = AD3.load(path)
    assert model.num_timesteps == 1100 and model._n_updates > 0
