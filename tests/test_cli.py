"""The main job (`python -m sb3_ad3`) trains, evaluates, saves, and says where, in words a TD3 user knows."""

import re

import pytest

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
    assert re.search(
        r"Weight lambda\(s\) at the end \(the actor ascends \(1 - lambda\) Q1 \+ lambda Q2 \[eq\. 6\]\), "
        r"over \d+ replay states: mean 0\.\d+",
        out,
    )
    frequency = re.search(
        r"In (\d+\.\d)% of all (\d+) updates the weight moved towards the smaller critic "
        r"\(the pessimistic choice, as TD3's min\), in the rest towards the larger \[Sign = \+1 in "
        r"eq\. 8\]",
        out,
    )
    assert frequency and 0 <= float(frequency.group(1)) <= 100
    assert "Sign (eq. 8) was" not in out  # the paper's jargon only in brackets
    model = AD3.load(path)
    assert model.num_timesteps == 1100 and model._n_updates == int(frequency.group(2)) > 0


def test_default_save_file_is_named_after_the_env(tmp_path, monkeypatch, capsys):
    from sb3_ad3.__main__ import default_save_path

    assert default_save_path("Pendulum-v1") == "ad3_Pendulum-v1"
    assert default_save_path("AD3/Maze1-v1") == "ad3_AD3-Maze1-v1"  # a file, not a folder AD3/
    monkeypatch.chdir(tmp_path)
    main(["--env", "MountainCarContinuous-v0", "--timesteps", "20", "--eval-episodes", "1", "--no-progress-bar"])
    assert f"Model saved to {tmp_path / 'ad3_MountainCarContinuous-v0.zip'}" in capsys.readouterr().out
    assert [p.name for p in tmp_path.iterdir()] == ["ad3_MountainCarContinuous-v0.zip"]


def test_discrete_action_space_is_refused_with_a_clear_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--env", "CartPole-v1", "--save-path", str(tmp_path / "model"), "--no-progress-bar"])
    assert exit_info.value.code == 2  # argparse's usage error
    err = capsys.readouterr().err
    assert "--env CartPole-v1 has the action space Discrete(2): AD3 needs a continuous (Box) action space" in err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("argv0", "usage"),
    [("/site-packages/sb3_ad3/__main__.py", "usage: python -m sb3_ad3 "), ("/venv/bin/sb3-ad3", "usage: sb3-ad3 ")],
)
def test_help_names_the_command_as_typed(monkeypatch, capsys, argv0, usage):
    monkeypatch.setattr("sys.argv", [argv0, "--help"])
    with pytest.raises(SystemExit):
        main(["--help"])
    assert capsys.readouterr().out.startswith(usage)
