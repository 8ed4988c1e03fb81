"""A new user's first steps with the front ends: type-checked zoo modules, a failed run that leaves no folder,
a ``-params`` typo named with its correction, help text for a terminal with the published guide's address,
``--version``."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

pytest.importorskip("rl_zoo3")

from sb3_ad3 import __version__, zoo
from sb3_ad3.__main__ import main as main_job
from sb3_ad3.zoo.config import DOCS_URL, docs_page, plain_text

ROOT = Path(__file__).resolve().parent.parent

zoo.register()


def run_zoo(command_line: str) -> None:
    zoo.main(shlex.split(command_line))


def test_a_run_failing_at_the_start_of_learn_leaves_no_run_folder(tmp_path, capsys, monkeypatch):
    """-tb without tensorboard fails in SB3's learn, before the first timestep: the run's folder (monitor.csv,
    the config) goes, the error reaches the user, and enjoy still finds the previous run's model."""
    import stable_baselines3.common.utils as sb3_utils

    common = (
        f"--algo td3 --env Pendulum-v1 -n 50 --eval-freq -1 -f {tmp_path} --allow-no-updates -params buffer_size:100"
    )
    run_zoo(f"train {common}")
    monkeypatch.setattr(sb3_utils, "SummaryWriter", None)  # as without tensorboard installed
    with pytest.raises(ImportError, match="tensorboard is not installed"):
        run_zoo(f"train {common} -tb {tmp_path / 'tb'}")
    assert sorted(path.name for path in (tmp_path / "td3").iterdir()) == ["Pendulum-v1_1"]
    assert "the run failed before training: its folder" in capsys.readouterr().err
    run_zoo(f"enjoy --algo td3 --env Pendulum-v1 -f {tmp_path} --no-render -n 100")
    assert "Episode Reward" in capsys.readouterr().out


def test_a_run_failing_after_its_first_timesteps_keeps_its_folder(tmp_path, monkeypatch):
    """Only a run that never trained loses its folder: one that fails later keeps what it wrote."""
    from stable_baselines3 import TD3

    original = TD3.train

    def failing_train(self, *args, **kwargs):
        raise RuntimeError("an update fails")

    monkeypatch.setattr(TD3, "train", failing_train)
    with pytest.raises(RuntimeError, match="an update fails"):
        run_zoo(
            f"train --algo td3 --env Pendulum-v1 -n 60 --eval-freq -1 -f {tmp_path} "
            "-params buffer_size:100 learning_starts:20"
        )
    monkeypatch.setattr(TD3, "train", original)
    assert (tmp_path / "td3" / "Pendulum-v1_1" / "Pendulum-v1" / "config.yml").is_file()


@pytest.mark.parametrize("n_timesteps", [700, 5000])
def test_a_params_typo_is_named_first_with_its_correction(tmp_path, n_timesteps):
    """With -n 700 the no-updates check would speak first (learning_starts is 30,000 in Table 1's file), with a
    larger -n the constructor's TypeError: the unknown key is named before either, with the closest key."""
    with pytest.raises(SystemExit) as stop:
        run_zoo(
            f"train --algo td3 --env Pendulum-v1 -n {n_timesteps} -params learning_startz:500 --eval-freq -1 "
            f"-f {tmp_path}"
        )
    message = str(stop.value.code)
    assert message.startswith(
        "sb3-ad3-zoo train: error: -params: TD3 has no hyperparameter 'learning_startz' "
        "(did you mean 'learning_starts'?)"
    ), message
    assert "learning_starts=" not in message  # not the no-updates check
    assert not (tmp_path / "td3").exists()


def test_known_params_pass_the_check():
    from sb3_ad3 import AD3, UTD3
    from sb3_ad3.zoo.manager import unknown_hyperparameters

    assert (
        unknown_hyperparameters(
            AD3,
            [
                "learning_starts",
                "weight_learning_rate",
                "noise_type",
                "noise_std_units",
                "policy_kwargs",
                "callback",
                "n_envs",
                "normalize",
                "env_wrapper",
            ],
        )
        is None
    )
    problem = unknown_hyperparameters(UTD3, ["buffer_size", "n_sample"])
    assert problem is not None and "'buffer_size', 'n_sample' (did you mean 'n_samples'?)" in problem


def test_zoo_help_is_plain_text_with_the_published_guide(capsys):
    run_zoo("--help")
    out = capsys.readouterr().out
    assert "``" not in out and not re.search(r":(class|mod|func):`", out), out
    assert "See docs/zoo.md" not in out and docs_page("zoo") in out  # an address, not a path of a clone
    assert "--num-threads 1" in out and "sb3_ad3.common.yaml_entry" in out
    with pytest.raises(SystemExit):
        run_zoo("train --help")
    out = capsys.readouterr().out
    assert "docs/" not in out.replace(DOCS_URL, "").split("sb3-ad3-zoo train, on top of")[-1]
    assert docs_page("zoo") in out and docs_page("checkpoints") in out


def test_published_guides_exist():
    """The addresses printed name pages built from docs/ (``docs/<name>.md``)."""
    assert DOCS_URL == "https://github.com/sb3-ad3/sb3-ad3/blob/main/docs"
    for name in ("zoo", "checkpoints"):
        assert docs_page(name).startswith(DOCS_URL) and (ROOT / "docs" / f"{name}.md").is_file()


def test_plain_text():
    assert plain_text("``-n`` and :class:`sb3_ad3.AD3`, :mod:`~sb3_ad3.common.yaml_entry`, :func:`this <x.y>`") == (
        "-n and sb3_ad3.AD3, yaml_entry, this"
    )


def test_both_commands_print_the_version(capsys):
    run_zoo("--version")
    assert capsys.readouterr().out.strip() == f"sb3-ad3-zoo {__version__}"
    with pytest.raises(SystemExit) as stop:
        main_job(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip().endswith(f" {__version__}")


def test_main_job_help_names_the_published_docs(capsys):
    with pytest.raises(SystemExit):
        main_job(["--help"])
    assert f"Documentation: {DOCS_URL}" in capsys.readouterr().out
