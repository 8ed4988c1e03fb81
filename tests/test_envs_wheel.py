"""An installed wheel, not just the source tree, registers the environments under ``sb3_ad3.envs``."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

CHECK = """
import importlib.util, os, sys
import gymnasium as gym
import sb3_ad3
from sb3_ad3.envs import ENV_IDS, make_eval_env

site = os.path.realpath(sys.argv[1])
assert os.path.realpath(sb3_ad3.envs.__file__).startswith(site), sb3_ad3.envs.__file__
assert importlib.util.find_spec("envs") is None, "a top-level module named envs is importable"
for env_id in ENV_IDS:
    env = gym.make(env_id)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert gym.spec(env_id).entry_point.startswith("sb3_ad3.envs."), gym.spec(env_id).entry_point
assert make_eval_env("AD3/Maze1-v1").spec.max_episode_steps == 100
print("ok", len(ENV_IDS))
"""


@pytest.mark.timeout(120)
def test_wheel_installs_envs_as_sb3_ad3_envs_and_registers_them(tmp_path):
    wheel_dir = tmp_path / "wheel"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(wheel_dir),
            str(REPO),
        ],
        check=True,
        cwd=tmp_path,
        capture_output=True,
    )
    (wheel,) = wheel_dir.glob("sb3_ad3-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    env_modules = {name for name in names if name.startswith("sb3_ad3/envs/") and name.endswith(".py")}
    expected = {f"sb3_ad3/envs/{path.name}" for path in (REPO / "envs").glob("*.py")}
    assert expected <= env_modules and "sb3_ad3/envs/__init__.py" in env_modules
    assert not [name for name in names if name.startswith("envs/")], "the wheel ships a top-level envs/"

    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    environment = {**os.environ, "PYTHONPATH": str(site)}
    result = subprocess.run(
        [sys.executable, "-c", CHECK, str(site)], cwd=tmp_path, env=environment, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr[-3000:]
    from sb3_ad3.envs import ENV_IDS

    assert result.stdout.strip().endswith(f"ok {len(ENV_IDS)}") and len(ENV_IDS) == 17  # 3 mazes, 2 x 6 arms, 2
