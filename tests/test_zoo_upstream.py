"""What the zoo front end uses of RL-Zoo, checked against the installed version: ``.ci/upstream`` installs the
newest RL-Zoo and SB3 within pyproject's ranges and runs these (``-m upstream``) with the zoo tests, so that a
moved name or option fails here instead of switching a check off."""

from __future__ import annotations

import inspect
import subprocess
import sys

import pytest

pytestmark = pytest.mark.upstream
rl_zoo3 = pytest.importorskip("rl_zoo3")


def test_the_tables_and_functions_the_front_end_uses():
    import rl_zoo3.cli
    from huggingface_sb3 import EnvironmentName
    from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
    from rl_zoo3.utils import ALGOS, StoreDict, get_latest_run_id, get_model_path

    assert rl_zoo3.ALGOS is ALGOS and isinstance(HYPERPARAMS_SAMPLER, dict) and isinstance(HYPERPARAMS_CONVERTER, dict)
    assert {"exp_id", "folder", "algo", "env_name", "load_best"} <= set(inspect.signature(get_model_path).parameters)
    assert list(inspect.signature(get_latest_run_id).parameters) == ["log_path", "env_name"]
    assert "eval(value)" in inspect.getsource(StoreDict)  # how the checks read a -params value
    assert str(EnvironmentName("AD3/Maze1-v1")) == "AD3-Maze1-v1"
    from sb3_ad3.zoo.cli import COMMANDS

    source = inspect.getsource(rl_zoo3.cli.main)
    assert "del sys.argv[1]" in source and all(f'"{command}"' in source for command in COMMANDS)


def test_every_option_the_checks_read_is_rl_zoos():
    from sb3_ad3.zoo.cli import peek_parser

    helps = "".join(
        subprocess.run([sys.executable, "-m", f"rl_zoo3.{script}", "--help"], capture_output=True, text=True).stdout
        for script in ("train", "enjoy")
    )
    for action in peek_parser()._actions:
        for option in action.option_strings:
            assert f"{option} " in helps or f"{option}," in helps or f"{option}\n" in helps, option


def test_rl_zoo_builds_the_noise_of_stock_keys_only():
    """RL-Zoo's manager makes action noise from noise_type/noise_std alone: our files' noise is a callback."""
    from rl_zoo3.exp_manager import ExperimentManager

    source = inspect.getsource(ExperimentManager)
    assert 'hyperparams.get("noise_type")' in source and "get_callback_list(hyperparams)" in source
