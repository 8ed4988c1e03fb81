"""The RL-Zoo layer: registration, the Table 1 files, the commands, Optuna, the rough edges fixed on our side."""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import math
import re
import shlex
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import optuna
import pytest
import torch as th
import yaml

pytest.importorskip("rl_zoo3")

from gymnasium import spaces
from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
from rl_zoo3.utils import ALGOS
from stable_baselines3.common.noise import NormalActionNoise

from sb3_ad3 import (
    AD3,
    UAD3,
    UDDPG,
    UTD3,
    DecayingNormalActionNoise,
    zoo,
)
from sb3_ad3.common.virtual_agents import VirtualAgentsMixin
from sb3_ad3.envs import EVAL_MAX_EPISODE_STEPS, TRAIN_MAX_EPISODE_STEPS
from sb3_ad3.zoo.samplers import CONVERTERS, SAMPLERS

th.set_num_threads(1)
zoo.register()

# Table 1, written out again here (not read from the package): (initial variance, memory, Train_num)
TABLE_1 = {
    **{f"AD3/Maze{k}-v1": (10.0, 10_000, 800_000) for k in (1, 2, 3)},
    **{f"AD3/RobotArm{k}-v{v}": (1.0, 30_000, 800_000) for k in range(2, 8) for v in (0, 1)},
    "AD3/CartPoleContinuous-v0": (10.0, 50_000, 100_000),
    "AD3/AcrobotContinuous-v0": (10.0, 10_000, 800_000),
    "MountainCarContinuous-v0": (10.0, 10_000, 800_000),
    "Pendulum-v1": (10.0, 30_000, 800_000),
}
MAX_EPS = {
    **{f"AD3/Maze{k}-v1": 500 for k in (1, 2, 3)},
    **{f"AD3/RobotArm{k}-v{v}": 200 for k in range(2, 8) for v in (0, 1)},
    "AD3/CartPoleContinuous-v0": 500,
    "AD3/AcrobotContinuous-v0": 500,
    "MountainCarContinuous-v0": 500,
    "Pendulum-v1": 200,
}
REPLAY_ALGOS = ("ad3", "td3", "ddpg")
UNBIASED_ALGOS = ("uad3", "uddpg", "utd3")
ALL_FILES = REPLAY_ALGOS + UNBIASED_ALGOS
# Every key of our files that the paper does not give, and how its comment must say so
NOT_FROM_PAPER = (
    "net_arch",
    "weight_net_arch",
    "weight_init",
    "policy_delay",
    "target_policy_noise",
    "target_noise_clip",
    "sign_rule",
)


def load_yaml(algo: str) -> dict[str, Any]:
    with open(zoo.hyperparams_path(algo)) as file:
        return yaml.safe_load(file)


def manager(tmp_path: Path, algo: str, env_id: str, hyperparams: dict[str, Any] | None = None, **kwargs: Any):
    """Our experiment manager as rl_zoo3.train builds it (argparse namespace aside)."""
    manager_class = zoo.ZooExperimentManager
    kwargs.setdefault("n_timesteps", 32)
    kwargs.setdefault("eval_freq", -1)
    kwargs.setdefault("seed", 0)
    kwargs.setdefault("verbose", 0)
    kwargs.setdefault("log_interval", -1)  # rl_zoo3.train passes -1 (no change)
    exp = manager_class(argparse.Namespace(), algo, env_id, str(tmp_path), hyperparams=hyperparams, **kwargs)
    exp.allow_no_updates = True  # most tests here shrink -n below the file's learning_starts
    exp.estimate_duration = False
    return exp


def run_zoo(command_line: str) -> None:
    """``sb3-ad3-zoo COMMAND_LINE``, in this process."""
    zoo.main(shlex.split(command_line))


def config_of(run_folder: Path, env_id: str) -> dict[str, Any]:
    with open(run_folder / env_id.replace("/", "-") / "config.yml") as file:
        return dict(yaml.load(file, Loader=yaml.UnsafeLoader))


# --- registration and defaults -------------------------------------------------------------------


def test_registered_in_rl_zoo():
    assert ALGOS["ad3"] is AD3 and ALGOS["uad3"] is UAD3 and ALGOS["uddpg"] is UDDPG and ALGOS["utd3"] is UTD3
    for algo in ("ad3", "uad3", "uddpg", "utd3"):
        assert HYPERPARAMS_SAMPLER[algo] is SAMPLERS[algo]
        assert HYPERPARAMS_CONVERTER[algo] is CONVERTERS[algo]
    import rl_zoo3.train

    assert rl_zoo3.train.ExperimentManager is zoo.ZooExperimentManager
    zoo.register()  # idempotent: the baselines' wrappers are not stacked
    assert not getattr(HYPERPARAMS_CONVERTER["td3"].__wrapped__, "_sb3_ad3", False)


def test_which_hyperparameter_file():
    ours = zoo.hyperparams_path
    assert zoo.resolve_config("ad3", "Pendulum-v1", None) == (ours("ad3"), True)
    assert zoo.resolve_config("uad3", "AD3/Maze1-v1", None) == (ours("uad3"), True)
    assert zoo.resolve_config("ad3", "LunarLanderContinuous-v3", None) == (ours("ad3"), True)
    # td3/ddpg: ours on the paper's tasks, RL-Zoo's elsewhere; an explicit choice wins
    assert zoo.resolve_config("td3", "AD3/RobotArm3-v0", None) == (ours("td3"), True)
    assert zoo.resolve_config("td3", "Pendulum-v1", None) == (ours("td3"), True)
    assert zoo.resolve_config("td3", "HalfCheetah-v4", None) == (None, False)
    assert zoo.resolve_config("td3", "Pendulum-v1", "zoo") == (None, False)
    assert zoo.resolve_config("ddpg", "HalfCheetah-v4", "paper") == (ours("ddpg"), True)
    assert zoo.resolve_config("ad3", "Pendulum-v1", "my.yml") == ("my.yml", False)
    assert Path(ours("ad3")).parent.name == "hyperparams" and Path(ours("ad3")).is_file()


def test_paper_protocol_defaults():
    argv = zoo.train_argv(["--algo", "ad3", "--env", "Pendulum-v1", "--eval-freq", "100"])
    parser = argparse.ArgumentParser()
    parser.add_argument("--eval-freq", type=int)
    parser.add_argument("--eval-episodes", type=int)
    parsed, _ = parser.parse_known_args(argv)
    assert parsed.eval_freq == 100 and parsed.eval_episodes == 100  # the user's value wins, the rest is the paper's
    one_thread = ["--num-threads", "1"]
    assert zoo.train_argv(["--algo", "td3", "--env", "HalfCheetah-v4"]) == [
        *one_thread,
        "--algo",
        "td3",
        "--env",
        "HalfCheetah-v4",
    ]
    assert "--eval-freq" not in zoo.train_argv(["--algo", "td3", "--env", "Pendulum-v1", "--conf-file", "zoo"])
    assert "--eval-episodes" not in zoo.train_argv(["--algo", "ad3", "--env", "Pendulum-v1", "-optimize"])
    assert zoo.enjoy_argv(["--algo", "ad3"], threads=False)[:2] == ["--folder", "logs"]
    assert zoo.enjoy_argv(["--algo", "ad3", "-f", "x"], threads=False) == ["--algo", "ad3", "-f", "x"]


def test_one_torch_thread_unless_told_otherwise():
    """rl_zoo3's own parsers read the final arguments: 1 thread by default, the user's --num-threads wins."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--num-threads", type=int, default=-1)  # rl_zoo3.train's and rl_zoo3.enjoy's option
    for build in (zoo.train_argv, zoo.enjoy_argv):
        assert parser.parse_known_args(build(["--algo", "ad3", "--env", "Pendulum-v1"]))[0].num_threads == 1
        assert parser.parse_known_args(build(["--algo", "ad3", "--num-threads", "3"]))[0].num_threads == 3
        assert parser.parse_known_args(build(["--algo", "ad3", "--num-threads", "-1"]))[0].num_threads == -1


def test_help_documents_the_front_ends_defaults(capsys):
    with pytest.raises(SystemExit):
        run_zoo("train --help")
    out = capsys.readouterr().out
    assert "--n-timesteps" in out  # RL-Zoo's own help, then ours
    assert re.search(r"--num-threads N\s+torch threads; default here 1", out) and "--allow-no-updates" in out
    run_zoo("--help")
    out = capsys.readouterr().out
    assert "One torch thread" in out and "sb3_ad3/hyperparams/" in out
    assert "record_video --algo ad3 --env Pendulum-v1 -n 200" in out


def test_enjoy_episodes_are_runout_on_the_papers_tasks():
    def limit(argv):
        parsed = zoo._peek(zoo.enjoy_argv(argv))
        return parsed.env_kwargs

    assert limit(["--algo", "ad3", "--env", "Pendulum-v1"]) == ["max_episode_steps:100"]  # Runout, not gym's 200
    assert limit(["--env", "AD3/CartPoleContinuous-v0"]) == ["max_episode_steps:1000"]
    # the user's other env kwargs are kept (a second --env-kwargs would replace them), the user's limit wins
    assert limit(["--env", "Pendulum-v1", "--env-kwargs", "g:9.0", "-n", "5"]) == ["max_episode_steps:100", "g:9.0"]
    assert limit(["--env", "Pendulum-v1", "--env-kwargs", "max_episode_steps:7"]) == ["max_episode_steps:7"]
    assert limit(["--env", "HalfCheetah-v4"]) is None
    assert "Runout" in zoo.describe_episodes(zoo.enjoy_argv(["--env", "Pendulum-v1"]))
    assert "at most 7 steps" in zoo.describe_episodes(["--env", "Pendulum-v1", "--env-kwargs", "max_episode_steps:7"])


def test_eval_env_has_runout_limit(tmp_path):
    exp = manager(tmp_path, "ad3", "MountainCarContinuous-v0")
    exp.read_hyperparameters()
    train_env = exp.create_envs(1, no_log=True)
    eval_env = exp.create_envs(1, eval_env=True)
    assert eval_env.envs[0].spec.max_episode_steps == EVAL_MAX_EPISODE_STEPS["MountainCarContinuous-v0"] == 500
    assert train_env.envs[0].spec.max_episode_steps == 999  # the YAML's env_kwargs apply in setup_experiment
    assert exp.env_kwargs == {}  # the training env's kwargs were not touched
    user = manager(tmp_path, "ad3", "Pendulum-v1", eval_env_kwargs={"max_episode_steps": 7})
    assert user.create_envs(1, eval_env=True).envs[0].spec.max_episode_steps == 7
    other = manager(tmp_path, "td3", "Pendulum-v1", config="zoo")
    assert other.create_envs(1, eval_env=True).envs[0].spec.max_episode_steps == 200  # gymnasium's own


# --- the hyperparameter files --------------------------------------------------------------------


@pytest.mark.parametrize("algo", ALL_FILES)
def test_file_is_table_1(algo):
    entries = load_yaml(algo)
    assert set(entries) == set(TABLE_1) == set(zoo.PAPER_ENV_IDS)
    for env_id, entry in entries.items():
        variance, memory, train_num = TABLE_1[env_id]
        assert entry["learning_rate"] == 0.001 and entry["tau"] == 0.01 and entry["gamma"] == 0.9, env_id
        assert (entry["noise_type"], entry["noise_std"], entry["noise_std_units"]) == (
            "decaying-normal",
            variance,
            "action",
        ), env_id
        assert entry["noise_decay"] == 0.9995, env_id
        if algo in ("ad3", "uad3"):
            assert entry["weight_learning_rate"] == 0.001, env_id
            assert entry["policy_delay"] == 1 and entry["target_policy_noise"] == 0.0, env_id
            assert entry["policy_kwargs"]["weight_type"] == "state", env_id
        if algo in REPLAY_ALGOS:
            assert entry["buffer_size"] == entry["learning_starts"] == memory, env_id
            assert entry["n_timesteps"] == memory + train_num, env_id
            assert entry["batch_size"] == 200 and entry["train_freq"] == 1 and entry["gradient_steps"] == 1, env_id
            assert entry["env_kwargs"]["max_episode_steps"] == MAX_EPS[env_id] == TRAIN_MAX_EPISODE_STEPS[env_id]
        else:
            assert entry["n_samples"] == 200, env_id
            assert entry["n_timesteps"] == train_num * 200, env_id
            assert not {"buffer_size", "batch_size", "learning_starts"} & set(entry), env_id
        if algo in ("td3", "ddpg"):
            assert entry["callback"] == "sb3_ad3.NoiseDecayCallback", env_id
        else:
            assert "callback" not in entry, env_id  # they decay the noise themselves
        if algo in ("td3", "utd3"):
            assert (entry["policy_delay"], entry["target_policy_noise"], entry["target_noise_clip"]) == (2, 0.2, 0.5)


@pytest.mark.parametrize("algo", ALL_FILES)
def test_values_not_from_the_paper_are_marked(algo):
    text = Path(zoo.hyperparams_path(algo)).read_text()
    for line in text.splitlines():
        key = line.split(":")[0].strip()
        if key in NOT_FROM_PAPER:
            assert re.search(r"our choice|not from the paper", line), line
        if key == "noise_std" and float(line.split(":")[1].split("#")[0]) >= 10.0:
            assert "Initial variance" in line


@pytest.mark.parametrize("algo", ALL_FILES)
def test_every_entry_builds_and_trains(tmp_path, algo):
    """Each entry of each file through the zoo's preprocessing into a model that learns a few steps:
    a typo in a key or a value fails here. Sizes are shrunk; everything else is the file's."""
    small = {"buffer_size": 64, "learning_starts": 16, "batch_size": 8} if algo in REPLAY_ALGOS else {"n_samples": 8}
    for env_id in load_yaml(algo):
        exp = manager(tmp_path / env_id.replace("/", "-"), algo, env_id, hyperparams=dict(small))
        model, saved = exp.setup_experiment()
        assert isinstance(model.action_noise, DecayingNormalActionNoise), env_id
        expected_sigma = TABLE_1[env_id][0] / ((model.action_space.high - model.action_space.low) / 2)
        assert np.allclose(model.action_noise._initial_sigma, expected_sigma), env_id
        assert saved["noise_std"] == TABLE_1[env_id][0]
        exp.learn(model)
        assert model._n_updates > 0, env_id
        # Var_dr decay per update; NoiseDecayCallback (td3, ddpg) sets it before each step, so the last
        # update is counted at the next step
        assert 0 <= model._n_updates - model.action_noise.num_updates <= (algo in ("td3", "ddpg")), env_id
        if algo in REPLAY_ALGOS:
            assert model.env.envs[0].spec.max_episode_steps == MAX_EPS[env_id], env_id


# --- noise in YAML -------------------------------------------------------------------------------


def test_noise_keys(tmp_path):
    exp = manager(
        tmp_path,
        "td3",
        "Pendulum-v1",
        hyperparams={
            "noise_type": "normal",
            "noise_std": 1.0,
            "noise_decay": None,
            "noise_min_std": None,
            "buffer_size": 64,
            "learning_starts": 16,
        },
    )
    model, _ = exp.setup_experiment()
    assert isinstance(model.action_noise, NormalActionNoise)
    assert np.allclose(model.action_noise._sigma, 0.5)  # 1.0 in action units on [-2, 2]
    exp = manager(
        tmp_path,
        "ad3",
        "Pendulum-v1",
        hyperparams={"noise_std": 0.2, "noise_std_units": "scaled", "noise_min_std": 0.1, "noise_decay": 0.5},
    )
    model, _ = exp.setup_experiment()
    noise = model.action_noise
    assert np.allclose(noise.sigma, 0.2) and noise._decay == 0.5
    noise.set_num_updates(10)
    assert np.allclose(noise.sigma, 0.1)
    with pytest.raises(ValueError, match="noise_std_units"):
        manager(tmp_path, "ad3", "Pendulum-v1", hyperparams={"noise_std_units": "volts"}).setup_experiment()
    with pytest.raises(ValueError, match="decaying-normal"):
        manager(tmp_path, "ad3", "Pendulum-v1", hyperparams={"noise_type": "normal"}).setup_experiment()


# --- before a run: its size, its duration, and no run without updates ------------------------------


def test_run_size_of_table_1_budgets(tmp_path):
    """Counted from the files: AD3 on Pendulum-v1 (memory 30,000 + Train_num 800,000) and UTD3 on a maze
    (800,000 iterations of 200 agents), both with the paper's evaluation (every 500 updates, 100 episodes)."""
    exp = manager(tmp_path / "ad3", "ad3", "Pendulum-v1", n_timesteps=-1, eval_freq=500, n_eval_episodes=100)
    model, _ = exp.setup_experiment()
    size = exp.announce_run(model)
    assert (size.timesteps, size.warmup_steps, size.update_steps, size.updates) == (830_000, 30_000, 800_000, 800_000)
    assert (size.evaluations, size.eval_episodes, size.eval_episode_steps) == (1660, 100, 100)  # Runout
    assert size.train_episode_steps == 200 and size.max_eval_steps == 16_600_000  # Max_EPS
    exp = manager(tmp_path / "utd3", "utd3", "AD3/Maze1-v1", n_timesteps=-1, eval_freq=500, n_eval_episodes=100)
    model, _ = exp.setup_experiment()
    size = exp.announce_run(model)
    assert (size.timesteps, size.warmup_steps, size.updates, size.n_samples) == (160_000_000, 0, 800_000, 200)
    assert (size.evaluations, size.eval_episode_steps) == (1600, 100)
    assert "800,000 iterations of 200 virtual agents" in size.describe()
    # a duration from rates: 30,000 x 1 ms + 800,000 x 2 ms training, 16.6 M x 0.1 ms evaluation at most
    ad3_size = zoo.run_size(
        AD3("MlpPolicy", "Pendulum-v1", learning_starts=30_000, buffer_size=1), 830_000, 500, 100, 100
    )
    assert zoo.Rates(1e-3, 2e-3, 1e-4).estimate(ad3_size) == pytest.approx((30.0 + 1600.0, 1660.0))
    description = zoo.Rates(1e-3, 2e-3, 1e-4).describe(ad3_size)
    assert description.startswith("about 55 min: training 27 min, evaluation at most 28 min")


def test_run_size_of_a_resumed_run_counts_what_is_left():
    """From timestep 50 of a run with learning_starts 100: 50 more warm-up steps, then updates; the evaluations
    on the run's schedule (every 100 calls: at 100, 200, 300)."""
    model = AD3("MlpPolicy", "Pendulum-v1", learning_starts=100, buffer_size=1)
    size = zoo.run_size(model, 250, 100, 1, 100, done_timesteps=50)
    assert (size.timesteps, size.warmup_steps, size.update_steps, size.updates) == (250, 50, 200, 200)
    assert size.evaluations == 3 and size.done_timesteps == 50
    assert size.describe().startswith(
        "resumed at timestep 50 of 300 (0 updates done); the remaining 250 timesteps = "
        "50 steps filling the replay memory"
    )

    class VirtualAgents(VirtualAgentsMixin):  # what run_size reads of UAD3, UDDPG, UTD3
        n_samples = 100

        def __init__(self):  # no host algorithm to build
            pass

    virtual = zoo.run_size(VirtualAgents(), 2000, 20, 3, 100, done_timesteps=2500)
    assert (virtual.updates, virtual.evaluations) == (20, 1)  # iterations 26..45: the evaluation at 40


def test_size_and_estimate_print_before_the_first_update(tmp_path, capsys, monkeypatch):
    """The file's full budget: the size and a probed duration are printed before learn() starts, and the
    probe leaves the model and the global random generators as they were."""
    exp = manager(tmp_path, "ad3", "Pendulum-v1", n_timesteps=-1, eval_freq=500, n_eval_episodes=100)
    exp.estimate_duration, exp.probe_seconds = True, 0.3
    model, _ = exp.setup_experiment()
    capsys.readouterr()
    printed_before_learning = []
    original = AD3.learn

    def learn(self, *args, **kwargs):
        if self is not model:  # the probe's copy
            return original(self, *args, **kwargs)
        printed_before_learning.append(capsys.readouterr().out)

    monkeypatch.setattr(AD3, "learn", learn)
    parameters = [p.clone() for p in model.policy.parameters()]
    rng = th.get_rng_state(), np.random.get_state()[1].copy()
    exp.learn(model)
    (out,) = printed_before_learning
    assert "Run size: 830,000 timesteps" in out
    estimate = re.search(
        r"Estimated duration: about ([\d.]+) (s|min|h|days): training .*, evaluation at most .* "
        r"\(([\d.]+) ms per step with an update, (\d+) us per evaluation step\), on this machine "
        r"with 1 torch thread\(s\), from a timed probe",
        out,
    )
    assert estimate, out
    assert 0.05 < float(estimate.group(3)) < 1000 and 1 <= int(estimate.group(4)) < 100_000
    assert th.equal(th.get_rng_state(), rng[0]) and (np.random.get_state()[1] == rng[1]).all()
    assert all(th.equal(p, q) for p, q in zip(model.policy.parameters(), parameters, strict=True))
    assert model.num_timesteps == 0 and model.replay_buffer.size() == 0 and model.action_noise.num_updates == 0


def test_a_seeded_run_is_the_same_with_and_without_the_probe(tmp_path, capsys):
    def final_actor(probe: bool, folder: str):
        exp = manager(
            tmp_path / folder,
            "td3",
            "Pendulum-v1",
            n_timesteps=400,
            hyperparams={
                "learning_starts": 100,
                "buffer_size": 2000,
                "batch_size": 32,
                "policy_kwargs": "dict(net_arch=[16])",
            },
        )
        exp.estimate_duration, exp.probe_seconds, exp.short_run_updates = probe, 0.1, 100
        model, _ = exp.setup_experiment()
        exp.learn(model)  # 300 updates: more than a short run here, so it is probed
        return [p.detach().clone() for p in model.actor.parameters()]

    with_probe, without = final_actor(True, "a"), final_actor(False, "b")
    assert "Estimated duration: about" in capsys.readouterr().out
    assert all(th.equal(p, q) for p, q in zip(with_probe, without, strict=True))


def test_the_estimate_never_stops_a_run(tmp_path, capsys, monkeypatch):
    """A failing probe warns and the run goes on; RL-Zoo's on-policy algorithms train without a size line."""

    def broken(*args, **kwargs):
        raise RuntimeError("no probe today")

    monkeypatch.setattr(zoo.sizing, "probe_rates", broken)
    exp = manager(
        tmp_path / "td3",
        "td3",
        "Pendulum-v1",
        n_timesteps=150,
        hyperparams={
            "learning_starts": 100,
            "buffer_size": 200,
            "batch_size": 8,
            "policy_kwargs": "dict(net_arch=[4])",
        },
    )
    exp.estimate_duration, exp.short_run_updates = True, 10
    model, _ = exp.setup_experiment()
    exp.learn(model)
    assert model._n_updates == 50
    assert "no duration estimate, the probe failed (RuntimeError: no probe today)" in capsys.readouterr().err
    run_zoo(
        f"train --algo ppo --env Pendulum-v1 -n 64 -params n_steps:32 batch_size:32 n_envs:1 --eval-freq -1 "
        f"-f {tmp_path}"
    )
    assert "Run size" not in capsys.readouterr().out
    assert (tmp_path / "ppo" / "Pendulum-v1_1" / "Pendulum-v1.zip").is_file()


def test_refuses_a_run_without_updates(tmp_path, capsys):
    with pytest.raises(SystemExit, match=r"-n 1000 is at most learning_starts=30000 .* -params learning_starts:100\b"):
        run_zoo(f"train --algo ad3 --env Pendulum-v1 -n 1000 --eval-freq -1 -f {tmp_path}")
    with pytest.raises(SystemExit, match=r"-n 100 is less than one iteration of utd3 \(n_samples=200"):
        run_zoo(f"train --algo utd3 --env AD3/Maze1-v1 -n 100 --eval-freq -1 -f {tmp_path}")
    assert not (tmp_path / "ad3").exists() or not list((tmp_path / "ad3").glob("*/*.zip"))
    # asked for explicitly: it runs, with a warning
    run_zoo(
        f"train --algo td3 --env Pendulum-v1 -n 50 -params buffer_size:100 --eval-freq -1 -f {tmp_path} "
        "--allow-no-updates"
    )
    assert "running anyway (--allow-no-updates)" in capsys.readouterr().err
    assert ALGOS["td3"].load(tmp_path / "td3" / "Pendulum-v1_1" / "Pendulum-v1.zip")._n_updates == 0
    assert zoo.ZooExperimentManager.allow_no_updates is False  # for this run only


def test_a_discrete_action_space_is_named(tmp_path):
    for algo in ("ad3", "td3", "uad3"):
        with pytest.raises(
            SystemExit,
            match=rf"{algo} needs a continuous \(Box\) action space; CartPole-v1 has "
            r"Discrete\(2\)$",
        ):
            run_zoo(f"train --algo {algo} --env CartPole-v1 -n 1000 --eval-freq -1 -f {tmp_path}")
    assert not (tmp_path / "ad3").exists()


def test_a_run_failing_before_training_leaves_no_run_folder(tmp_path, capsys):
    """A run that fails in the constructor (here a policy_kwargs key TD3's policy lacks) leaves no empty run
    folder, so enjoy still finds the last run; a typo in a -params key is named before anything is made."""
    common = f"--algo td3 --env Pendulum-v1 -n 50 --eval-freq -1 -f {tmp_path} --allow-no-updates"
    run_zoo(f"train {common} -params buffer_size:100 policy_kwargs:dict(net_arch=[4])")
    with pytest.raises(TypeError, match="net_arc"):
        run_zoo(f"train {common} -params buffer_size:100 policy_kwargs:dict(net_arc=[4])")
    assert sorted(path.name for path in (tmp_path / "td3").iterdir()) == ["Pendulum-v1_1"]
    assert "Pendulum-v1_2 is removed" in capsys.readouterr().err
    with pytest.raises(SystemExit, match=r"has no hyperparameter 'learning_rat' \(did you mean 'learning_rate'\?\)"):
        run_zoo(f"train {common} -params buffer_size:100 learning_rat:0.001")
    assert sorted(path.name for path in (tmp_path / "td3").iterdir()) == ["Pendulum-v1_1"]
    run_zoo(f"enjoy --algo td3 --env Pendulum-v1 -f {tmp_path} --no-render -n 100")
    assert "Episode Reward" in capsys.readouterr().out


def test_a_failing_best_model_save_leaves_the_previous_best_model(tmp_path, monkeypatch):
    """The zoo's evaluations write best_model.zip whole or not at all (a save that raises, e.g. on an
    unpicklable attribute, used to leave a truncated or empty file)."""
    import pickle

    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import configure

    from sb3_ad3.zoo.checkpointing import save_best_model_atomically

    model = AD3("MlpPolicy", "Pendulum-v1", learning_starts=10, buffer_size=100, policy_kwargs={"net_arch": [4]})
    eval_env = make_vec_env("Pendulum-v1", env_kwargs={"max_episode_steps": 5})
    evaluation = EvalCallback(eval_env, best_model_save_path=str(tmp_path), eval_freq=1, n_eval_episodes=1, verbose=0)
    save_best_model_atomically(evaluation)
    model.set_logger(configure(None, []))
    evaluation.init_callback(model)
    best = tmp_path / "best_model.zip"
    best.write_bytes(b"the previous best model")
    original = AD3.save

    def failing_save(self, path, *args, **kwargs):
        if hasattr(path, "write"):
            path.write(b"the first bytes")
        else:
            Path(f"{path}.zip").write_bytes(b"")  # what a save in place leaves
        raise pickle.PicklingError("Cannot pickle files that are not opened for reading")

    monkeypatch.setattr(AD3, "save", failing_save)
    with pytest.raises(pickle.PicklingError):
        evaluation.on_step()  # an evaluation, a new best: the model is saved
    assert best.read_bytes() == b"the previous best model" and list(tmp_path.iterdir()) == [best]
    monkeypatch.setattr(AD3, "save", original)
    evaluation.best_mean_reward = -np.inf
    evaluation.on_step()
    assert AD3.load(best).policy.state_dict().keys() == model.policy.state_dict().keys()


def test_noise_is_described_once_in_its_own_units():
    box = spaces.Box(-2, 2, (1,))
    assert zoo.describe_noise("decaying-normal", 10.0, "action", box, 0.9995) == (
        "decaying-normal, std 10 in action units, actions in [-2, 2]; std x 0.9995 per update"
    )
    assert zoo.describe_noise("normal", [0.1, 0.2], "scaled", spaces.Box(-1, 1, (2,))) == (
        "normal, std [0.1, 0.2] in scaled units (a fraction of the half-range), actions in [-1, 1]"
    )
    floor = zoo.describe_noise("decaying-normal", 1.0, "scaled", box, None, 0.1)
    assert floor.endswith("x 0.9995 per update, floor 0.1")


# --- the commands, end to end --------------------------------------------------------------------


@pytest.fixture(scope="module")
def ad3_run(tmp_path_factory) -> Path:
    """``train --algo ad3 --env Pendulum-v1`` from our YAML, short, with the paper's evaluation."""
    logs = tmp_path_factory.mktemp("logs")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        run_zoo(
            "train --algo ad3 --env Pendulum-v1 -n 600 -params learning_starts:100 buffer_size:600 "
            f"--eval-freq 300 --eval-episodes 2 --seed 0 -f {logs}"
        )
    (logs / "stdout.txt").write_text(out.getvalue())
    return logs


def test_train_ad3_from_our_yaml(ad3_run):
    out = (ad3_run / "stdout.txt").read_text()
    # the size before training; a short run is not probed
    assert (
        "Run size: 600 timesteps = 100 steps filling the replay memory (learning_starts) + 500 steps with 500 updates; "
        "training episodes of at most 200 steps; 2 evaluations x 2 episodes of at most 100 steps "
        "(up to 400 evaluation steps)\nA short run (1 torch thread(s)): no duration probe"
    ) in out
    assert out.index("Run size") < out.index("Eval num_timesteps=300")
    # the noise, once, in the file's units
    noise = (
        "Exploration noise: decaying-normal, std 10 in action units, actions in [-2, 2]; std x 0.9995 per update, "
        "floor 0.2\n"
    )
    assert out.count(noise) == 1
    assert "DecayingNormalActionNoise(" not in out and "Applying" not in out
    run = ad3_run / "ad3" / "Pendulum-v1_1"
    assert (run / "Pendulum-v1.zip").is_file()
    config = config_of(run, "Pendulum-v1")
    assert config["batch_size"] == 200 and config["noise_std"] == 10.0 and config["learning_starts"] == 100
    evaluations = np.load(run / "evaluations.npz")
    assert list(evaluations["timesteps"]) == [300, 600]
    assert (evaluations["ep_lengths"] == EVAL_MAX_EPISODE_STEPS["Pendulum-v1"]).all()  # Runout, not Max_EPS
    model = AD3.load(run / "Pendulum-v1.zip")
    assert model._n_updates == 500 and model.action_noise.num_updates == 500


def test_enjoy_loads_ad3_with_one_slot_buffer(ad3_run, monkeypatch, capsys):
    seen: dict[str, Any] = {}
    original = AD3.load.__func__

    def spy(cls, path, *args, **kwargs):
        seen.update(kwargs)
        model = original(cls, path, *args, **kwargs)
        seen["buffer"] = model.replay_buffer.buffer_size
        return model

    monkeypatch.setattr(AD3, "load", classmethod(spy))
    run_zoo(f"enjoy --algo ad3 --env Pendulum-v1 -f {ad3_run} --no-render -n 250")
    assert seen["buffer_size"] == 1 and seen["buffer"] == 1  # RL-Zoo does this only for the algorithms it lists
    out = capsys.readouterr().out
    assert "Episode Reward" in out and "Mean reward" in out
    # the paper's evaluation episodes (Runout 100), as in train's evaluations, not gymnasium's 200
    assert out.startswith("Episodes of at most 100 steps (Table 1's Runout, the paper's evaluation length")
    assert out.count("Episode Length 100") == 2
    assert ALGOS["ad3"] is AD3  # restored after enjoy


def test_record_video_of_ad3(ad3_run, tmp_path):
    pytest.importorskip("moviepy")
    pytest.importorskip("pygame")
    run_zoo(f"record_video --algo ad3 --env Pendulum-v1 -f {ad3_run} -n 30 -o {tmp_path}")
    assert [path.suffix for path in tmp_path.iterdir()] == [".mp4"]


def test_train_uad3_maze_without_conf_file(tmp_path, capsys):
    run_zoo(
        "train --algo uad3 --env AD3/Maze1-v1 -n 4000 -params n_samples:100 --eval-freq 20 --eval-episodes 3 "
        f"--seed 0 -f {tmp_path} --num-threads 1"
    )
    out = capsys.readouterr().out
    assert f"Loading hyperparameters from: {zoo.hyperparams_path('uad3')}" in out
    run = tmp_path / "uad3" / "AD3-Maze1-v1_1"
    config = config_of(run, "AD3/Maze1-v1")
    assert config["n_samples"] == 100 and config["noise_std"] == 10.0
    evaluations = np.load(run / "evaluations.npz")
    # eval_freq counts iterations (= updates) of 100 transitions: every 20 updates = 2000 timesteps
    assert list(evaluations["timesteps"]) == [2000, 4000]
    assert (evaluations["ep_lengths"] <= EVAL_MAX_EPISODE_STEPS["AD3/Maze1-v1"]).all()
    model = UAD3.load(run / "AD3-Maze1-v1.zip")
    assert model._n_updates == 40
    # RL-Zoo's plots from evaluations.npz (run folders spell the id with "-")
    run_zoo(f"all_plots -a uad3 -e AD3-Maze1-v1 -f {tmp_path} --no-display -o {tmp_path}/plot")
    assert (tmp_path / "plot.pkl").is_file()
    run_zoo(f"enjoy --algo uad3 --env AD3/Maze1-v1 -f {tmp_path} --no-render -n 120 --env-kwargs max_episode_steps:50")
    assert "Episode Reward" in capsys.readouterr().out


# --- Optuna --------------------------------------------------------------------------------------


def test_samplers_match_converters():
    """A trial reloaded with --trial-id (converter) builds the model that was tuned (sampler)."""
    for algo, sample in SAMPLERS.items():
        trial = optuna.trial.FixedTrial(
            {
                "one_minus_gamma": 0.1,
                "learning_rate": 1e-3,
                "tau": 0.01,
                "net_arch": "big",
                "noise_std": 5.0,
                "noise_decay": 0.9995,
                "weight_learning_rate": 2e-3,
                "weight_net_arch": "small",
                "weight_type": "state",
                "weight_squash": "sigmoid",
                "batch_size": 200,
                "n_samples": 200,
            }
        )
        sampled = sample(trial, 2, 1, {})
        converted = CONVERTERS[algo](trial.params)
        noise = sampled.pop("action_noise")
        assert np.allclose(noise.sigma, [5.0, 5.0]) and noise._decay == 0.9995
        assert converted.pop("noise_type") == "decaying-normal" and converted.pop("noise_std_units") == "scaled"
        assert converted.pop("noise_std") == 5.0 and converted.pop("noise_decay") == 0.9995
        assert converted.pop("noise_min_std") is None
        assert converted == sampled, algo
        assert math.isclose(sampled["gamma"], 0.9)
        assert sampled["policy_kwargs"]["net_arch"] == [400, 300]
        ctor = {"ad3": AD3, "uad3": UAD3, "uddpg": UDDPG, "utd3": UTD3}[algo]
        ctor("MlpPolicy", "AD3/Maze1-v1", **sampled)  # every key is a constructor argument


def _journal(path: Path) -> optuna.storages.JournalStorage:
    return optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(path)))


def test_optimize_two_jobs_journal_and_reload(tmp_path, capsys):
    """-optimize with two parallel jobs on a journal file; UAD3 trials are evaluated (its callbacks run
    once per iteration); the best trial reloads with --trial-id."""
    storage = tmp_path / "study.log"
    run_zoo(
        "train --algo uad3 --env AD3/Maze1-v1 -n 1600 -optimize --n-trials 4 --n-jobs 2 "
        f"--storage {storage} --study-name maze --seed 1 --no-optim-plots -f {tmp_path}/logs --num-threads 1 "
        "--eval-episodes 2"
    )
    out = capsys.readouterr().out
    study = optuna.load_study(storage=_journal(storage), study_name="maze")
    complete = study.get_trials(states=[optuna.trial.TrialState.COMPLETE])
    assert len(complete) == 4
    assert all(np.isfinite(trial.value) for trial in complete)  # evaluated, not RL-Zoo's -inf
    best = study.best_trial
    assert f"Best trial number: {best.number}" in out
    # the hint evaluates as the trials were: once in the run, here 1,600 / n_samples iterations in
    assert f"--eval-freq {1600 // best.params['n_samples']} --eval-episodes 2 --storage" in out
    # the study's size first; the file's noise said to be the file's; each trial's own noise
    assert "Study: 4 trials, 2 at a time; each trial (the file's settings, trials sample their own): 1,600 " in out
    assert "Exploration noise of the file: decaying-normal, std 10 in action units" in out
    for trial in complete:
        std = trial.params["noise_std"]
        assert f"Trial {trial.number}: exploration noise decaying-normal, std {std:.3g} in scaled units" in out
    run_zoo(
        f"train --algo uad3 --env AD3/Maze1-v1 -n 800 --storage {storage} --study-name maze "
        f"--trial-id {best.number} --eval-freq -1 -f {tmp_path}/reload --num-threads 1"
    )
    config = config_of(tmp_path / "reload" / "uad3" / "AD3-Maze1-v1_1", "AD3/Maze1-v1")
    for key in ("learning_rate", "weight_learning_rate", "tau", "n_samples", "noise_std", "noise_decay"):
        assert config[key] == best.params[key], key
    assert config["policy_kwargs"]["weight_type"] == best.params["weight_type"]
    model = UAD3.load(tmp_path / "reload" / "uad3" / "AD3-Maze1-v1_1" / "AD3-Maze1-v1.zip")
    assert np.allclose(model.action_noise._initial_sigma, best.params["noise_std"])  # scaled units


def test_optimize_in_memory_two_jobs(tmp_path, capsys):
    """-optimize with RL-Zoo's default storage (in memory) and two parallel jobs, UDDPG's sampler."""
    run_zoo(
        "train --algo uddpg --env Pendulum-v1 -n 800 -optimize --n-trials 2 --n-jobs 2 --seed 2 "
        f"--no-optim-plots -f {tmp_path} --num-threads 1 --eval-episodes 1"
    )
    out = capsys.readouterr().out
    assert "Number of finished trials:  2" in out and "Best trial number:" in out
    assert "The study was in memory and ends here. To train with its best trial, run it with a storage" in out
    assert "Value:  -inf" not in out


def test_optimize_hint_trains_what_was_tuned(tmp_path, capsys):
    """The command printed after -optimize starts with an executable that exists (not a bare name that may
    not be on PATH) and carries the study's -n, -params and --env-kwargs (not Table 1's budget), less the
    -params keys the trial sets (the sampled value won in the study); pasted, it trains the best trial so."""
    storage = tmp_path / "study.log"
    run_zoo(
        "train --algo td3 --env Pendulum-v1 -n 40 -params buffer_size:100 learning_starts:20 gamma:0.5 "
        "--env-kwargs max_episode_steps:30 -optimize --n-trials 1 --no-optim-plots --eval-episodes 1 "
        f"--storage {storage} --study-name hint --seed 0 -f {tmp_path}/logs"
    )
    out = capsys.readouterr().out
    hint = next(line for line in out.splitlines() if line.startswith("Train with it: "))
    words = shlex.split(hint.removeprefix("Train with it: "))
    executable, args = words[: words.index("train")], words[words.index("train") + 1 :]
    assert Path(executable[0]).is_file(), hint
    assert Path(executable[0]).name == "sb3-ad3-zoo" or executable[1:] == ["-m", "sb3_ad3.zoo"], hint
    line = shlex.join(args)
    # the trials' evaluations (-n / --n-evaluations steps apart, --eval-episodes each), not Table 1's protocol
    for part in (
        "--algo td3",
        "--env Pendulum-v1",
        "-n 40",
        "-params buffer_size:100 learning_starts:20",
        "--env-kwargs max_episode_steps:30",
        f"--storage {storage}",
        "--study-name hint",
        "--trial-id 0",
        "--eval-freq 40 --eval-episodes 1",
    ):
        assert part in line, (part, hint)
    for study_only in ("gamma:0.5", "-optimize", "--n-trials", "--no-optim-plots"):
        assert study_only not in args, (study_only, hint)
    best = optuna.load_study(storage=_journal(storage), study_name="hint").best_trial
    run_zoo(shlex.join(["train", *args]))
    (model_path,) = (tmp_path / "logs" / "td3").glob("Pendulum-v1_*/Pendulum-v1.zip")
    model = ALGOS["td3"].load(model_path)
    with open(model_path.parent / "Pendulum-v1" / "args.yml") as file:
        run_args = dict(yaml.load(file, Loader=yaml.UnsafeLoader))
    assert run_args["n_timesteps"] == 40 and run_args["env_kwargs"] == {"max_episode_steps": 30}
    assert run_args["eval_freq"] == 40 and run_args["eval_episodes"] == 1
    assert "(it evaluates as the trials were: 1 x 1 episodes;" in out
    assert model.buffer_size == 100 and model.learning_starts == 20
    assert math.isclose(model.gamma, 1 - best.params["one_minus_gamma"])  # the trial's, not -params'


def test_command_name_is_how_the_process_started(monkeypatch):
    """The hints name the front end as it was started, also while a command runs (the front end then
    sets sys.argv to RL-Zoo's), and otherwise by a path or interpreter that exists."""
    monkeypatch.setattr(zoo.config.sys, "argv", ["sb3-ad3-zoo train", "--algo", "ad3"])
    script = ModuleType("__main__")
    script.__file__ = "/somewhere/.venv/bin/sb3-ad3-zoo"
    monkeypatch.setitem(zoo.config.sys.modules, "__main__", script)
    monkeypatch.setattr(zoo.config.sys, "orig_argv", ["python", ".venv/bin/sb3-ad3-zoo", "train"])
    assert zoo.config.command_name() == ".venv/bin/sb3-ad3-zoo"
    module = ModuleType("__main__")
    module.__spec__ = importlib.util.find_spec("sb3_ad3.zoo.__main__")
    monkeypatch.setitem(zoo.config.sys.modules, "__main__", module)
    monkeypatch.setattr(zoo.config.sys, "orig_argv", [".venv/bin/python", "-m", "sb3_ad3.zoo", "train"])
    assert zoo.config.command_name() == ".venv/bin/python -m sb3_ad3.zoo"
    monkeypatch.setitem(zoo.config.sys.modules, "__main__", ModuleType("__main__"))  # called from Python
    first = shlex.split(zoo.config.command_name())[0]
    assert Path(first).is_file() and first != "sb3-ad3-zoo"


def test_reload_td3_trials_with_and_without_noise(tmp_path):
    """RL-Zoo's td3 sampler draws noise_type None; reloading such a trial used to pass noise_std to TD3.
    Trial 0 also checks that --trial-id 0 is not ignored (RL-Zoo skips a falsy id)."""
    storage = tmp_path / "td3.log"
    study = optuna.create_study(storage=_journal(storage), study_name="td3", direction="maximize")
    distributions = {
        "one_minus_gamma": optuna.distributions.FloatDistribution(0.0001, 0.03, log=True),
        "batch_size_pow": optuna.distributions.IntDistribution(2, 11),
        "learning_rate": optuna.distributions.FloatDistribution(1e-5, 0.002, log=True),
        "train_freq": optuna.distributions.IntDistribution(1, 10),
        "tau": optuna.distributions.FloatDistribution(0.001, 0.08, log=True),
        "noise_type": optuna.distributions.CategoricalDistribution(["ornstein-uhlenbeck", "normal", None]),
        "noise_std": optuna.distributions.FloatDistribution(0, 0.5),
        "net_arch": optuna.distributions.CategoricalDistribution(["small", "medium", "big"]),
    }
    for number, noise_type in enumerate(("normal", None)):
        params = {
            "one_minus_gamma": 0.01,
            "batch_size_pow": 5,
            "learning_rate": [3e-4, 5e-4][number],
            "train_freq": 1,
            "tau": 0.02,
            "noise_type": noise_type,
            "noise_std": 0.3,
            "net_arch": "small",
        }
        study.add_trial(optuna.trial.create_trial(params=params, distributions=distributions, value=float(number)))
    for number in (0, 1):
        logs = tmp_path / f"logs{number}"
        run_zoo(
            f"train --algo td3 --env Pendulum-v1 -n 40 --storage {storage} --study-name td3 --trial-id {number} "
            f"-params buffer_size:100 learning_starts:20 --eval-freq -1 -f {logs} --num-threads 1 --seed 0"
        )
        model_path = logs / "td3" / "Pendulum-v1_1" / "Pendulum-v1.zip"
        model = ALGOS["td3"].load(model_path)
        assert model.lr_schedule(1.0) == [3e-4, 5e-4][number] and model.batch_size == 32
        if number == 0:
            assert isinstance(model.action_noise, NormalActionNoise)
            assert np.allclose(model.action_noise._sigma, 0.3)  # the trial's scaled std, not our YAML's
        else:
            assert model.action_noise is None


def test_td3_sampler_without_noise_tunes_without_noise():
    trial = optuna.trial.FixedTrial(
        {
            "one_minus_gamma": 0.01,
            "batch_size_pow": 5,
            "learning_rate": 1e-3,
            "train_freq": 1,
            "tau": 0.01,
            "noise_type": None,
            "noise_std": 0.1,
            "net_arch": "small",
        }
    )
    assert HYPERPARAMS_SAMPLER["td3"](trial, 1, 1, {"using_her_replay_buffer": False})["action_noise"] is None
