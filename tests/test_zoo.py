"""The RL-Zoo layer: registration, the Table 1 files, the commands, Optuna, the rough edges fixed on our side."""

from __future__ import annotations

import argparse
import math
import re
import shlex
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import pytest
import torch as th
import yaml

pytest.importorskip("rl_zoo3")

from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
from rl_zoo3.utils import ALGOS
from stable_baselines3.common.noise import NormalActionNoise

from sb3_ad3 import (
    AD3,
    UAD3,
    UDDPG,
    DecayingNormalActionNoise,
    zoo,
)
from sb3_ad3.envs import EVAL_MAX_EPISODE_STEPS, TRAIN_MAX_EPISODE_STEPS
from sb3_ad3.zoo_samplers import CONVERTERS, SAMPLERS

th.set_num_threads(1)
zoo.register()

# Table 1, written out again here (not read from the package): (initial variance, memory, Train_num)
TABLE_1 = {
    **{f"AD3/Maze{k}-v1": (10.0, 10_000, 800_000) for k in (1, 2, 3)},
    **{f"AD3/RobotArm{k}-v0": (1.0, 30_000, 800_000) for k in range(2, 8)},
    "AD3/CartPoleContinuous-v0": (10.0, 50_000, 100_000),
    "AD3/AcrobotContinuous-v0": (10.0, 10_000, 800_000),
    "MountainCarContinuous-v0": (10.0, 10_000, 800_000),
    "Pendulum-v1": (10.0, 30_000, 800_000),
}
MAX_EPS = {
    **{f"AD3/Maze{k}-v1": 500 for k in (1, 2, 3)},
    **{f"AD3/RobotArm{k}-v0": 200 for k in range(2, 8)},
    "AD3/CartPoleContinuous-v0": 500,
    "AD3/AcrobotContinuous-v0": 500,
    "MountainCarContinuous-v0": 500,
    "Pendulum-v1": 200,
}
REPLAY_ALGOS = ("ad3", "td3", "ddpg")
UNBIASED_ALGOS = ("uad3", "uddpg")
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
    manager_class = zoo._zoo_classes()["ZooExperimentManager"]
    kwargs.setdefault("n_timesteps", 32)
    kwargs.setdefault("eval_freq", -1)
    kwargs.setdefault("seed", 0)
    kwargs.setdefault("verbose", 0)
    kwargs.setdefault("log_interval", -1)  # rl_zoo3.train passes -1 (no change)
    return manager_class(argparse.Namespace(), algo, env_id, str(tmp_path), hyperparams=hyperparams, **kwargs)


def run_zoo(command_line: str) -> None:
    """``sb3-ad3-zoo COMMAND_LINE``, in this process."""
    zoo.main(shlex.split(command_line))


def config_of(run_folder: Path, env_id: str) -> dict[str, Any]:
    with open(run_folder / env_id.replace("/", "-") / "config.yml") as file:
        return dict(yaml.load(file, Loader=yaml.UnsafeLoader))


# --- registration and defaults -------------------------------------------------------------------


def test_registered_in_rl_zoo():
    assert ALGOS["ad3"] is AD3 and ALGOS["uad3"] is UAD3 and ALGOS["uddpg"] is UDDPG
    for algo in ("ad3", "uad3", "uddpg"):
        assert HYPERPARAMS_SAMPLER[algo] is SAMPLERS[algo]
        assert HYPERPARAMS_CONVERTER[algo] is CONVERTERS[algo]
    import rl_zoo3.train

    assert rl_zoo3.train.ExperimentManager is zoo._zoo_classes()["ZooExperimentManager"]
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
    assert zoo.train_argv(["--algo", "td3", "--env", "HalfCheetah-v4"]) == ["--algo", "td3", "--env", "HalfCheetah-v4"]
    assert "--eval-freq" not in zoo.train_argv(["--algo", "td3", "--env", "Pendulum-v1", "--conf-file", "zoo"])
    assert "--eval-episodes" not in zoo.train_argv(["--algo", "ad3", "--env", "Pendulum-v1", "-optimize"])
    assert zoo.enjoy_argv(["--algo", "ad3"])[:2] == ["--folder", "logs"]
    assert zoo.enjoy_argv(["--algo", "ad3", "-f", "x"]) == ["--algo", "ad3", "-f", "x"]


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
        if algo == "td3":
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


# --- the commands, end to end --------------------------------------------------------------------


@pytest.fixture(scope="module")
def ad3_run(tmp_path_factory) -> Path:
    """``train --algo ad3 --env Pendulum-v1`` from our YAML, short, with the paper's evaluation."""
    logs = tmp_path_factory.mktemp("logs")
    run_zoo(
        "train --algo ad3 --env Pendulum-v1 -n 600 -params learning_starts:100 buffer_size:600 "
        f"--eval-freq 300 --eval-episodes 2 --seed 0 -f {logs} --num-threads 1"
    )
    return logs


def test_train_ad3_from_our_yaml(ad3_run, capsys):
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
    run_zoo(f"enjoy --algo ad3 --env Pendulum-v1 -f {ad3_run} --no-render -n 250 --num-threads 1")
    assert seen["buffer_size"] == 1 and seen["buffer"] == 1  # RL-Zoo does this only for the algorithms it lists
    out = capsys.readouterr().out
    assert "Episode Reward" in out and "Mean reward" in out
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
        ctor = {"ad3": AD3, "uad3": UAD3, "uddpg": UDDPG}[algo]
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
    assert "Value:  -inf" not in out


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
