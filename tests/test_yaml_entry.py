"""One builder of models from the YAML entries (sb3_ad3.common.yaml_entry): safe policy_kwargs, the noise
types, the callbacks, paper_hyperparams, and the same model for the zoo and the benchmark runner."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import TD3
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

from sb3_ad3 import AD3, UAD3, UDDPG, UTD3, DecayingNormalActionNoise, NoiseDecayCallback, paper_hyperparams
from sb3_ad3.common.yaml_entry import (
    build_action_noise,
    build_callbacks,
    build_model,
    hyperparams_path,
    learns_from_virtual_agents,
    load_entry,
    model_kwargs,
    noise_keys,
    parse_kwargs,
)
from sb3_ad3.envs import make_train_env

th.set_num_threads(1)
ROOT = Path(__file__).resolve().parents[1]
PENDULUM = spaces.Box(-2.0, 2.0, (1,))


# --- policy_kwargs as text --------------------------------------------------------------------------------


def test_policy_kwargs_text_is_parsed():
    assert parse_kwargs("dict(net_arch=[400, 300], weight_init=0.5, weight_type='state')") == {
        "net_arch": [400, 300],
        "weight_init": 0.5,
        "weight_type": "state",
    }
    parsed = parse_kwargs("dict(net_arch=dict(pi=[64], qf=[64, 64]), activation_fn=nn.ReLU, log_std_init=-2)")
    assert parsed == {"net_arch": {"pi": [64], "qf": [64, 64]}, "activation_fn": th.nn.ReLU, "log_std_init": -2}
    assert parse_kwargs("{'optimizer_class': th.optim.AdamW, 'squash': True}")["optimizer_class"] is th.optim.AdamW
    mapping = {"net_arch": [16]}
    copy = parse_kwargs(mapping)
    copy["net_arch"].append(8)
    assert mapping == {"net_arch": [16]} and parse_kwargs(None) == {}


def test_malicious_policy_kwargs_are_refused_unrun(tmp_path):
    marker = tmp_path / "ran"
    text = f"dict(net_arch=[64], x=__import__('pathlib').Path({str(marker)!r}).touch())"
    with pytest.raises(ValueError, match="policy_kwargs: cannot read") as error:
        parse_kwargs(text)
    assert text in str(error.value)  # the bad text, named
    assert not marker.exists()
    for bad, why in [
        ("dict(a=open('x'))", "a call of open"),
        ("os.system", "the name 'os.system'"),
        ("dict(**globals())", "'\\*\\*'"),
        ("nn.Module.__subclasses__", "the name"),
        ("dict(a=", "never closed"),
        ("[64, 64]", "not a mapping"),
    ]:
        with pytest.raises(ValueError, match=why):
            parse_kwargs(bad)
    with pytest.raises(ValueError, match="policy_kwargs"):  # the builder refuses it too
        model_kwargs({"policy_kwargs": "dict(a=exec('1'))"}, PENDULUM)


# --- noise ------------------------------------------------------------------------------------------------


def test_noise_types():
    assert build_action_noise(None, 0.3, PENDULUM) is None
    decaying = build_action_noise("decaying-normal", 10.0, PENDULUM, "action", 0.9, 1.0)
    assert isinstance(decaying, DecayingNormalActionNoise)
    assert np.allclose(decaying._initial_sigma, 5.0) and decaying._decay == 0.9  # 10 on a half-range of 2
    decaying.set_num_updates(100)
    assert np.allclose(decaying.sigma, 0.5)  # the floor, 1.0 in action units
    scaled = build_action_noise("decaying-normal", 0.2, PENDULUM)  # units default to scaled, decay to 0.9995
    assert np.allclose(scaled._initial_sigma, 0.2) and scaled._decay == 0.9995
    normal = build_action_noise("normal", 1.0, PENDULUM, "action")
    assert isinstance(normal, NormalActionNoise) and np.allclose(normal._sigma, 0.5)
    two = spaces.Box(np.array([-1.0, -4.0], np.float32), np.array([1.0, 4.0], np.float32))
    ou = build_action_noise(" ornstein-uhlenbeck ", [0.5, 2.0], two, "action")
    assert isinstance(ou, OrnsteinUhlenbeckActionNoise) and np.allclose(ou._sigma, [0.5, 0.5])
    assert np.allclose(build_action_noise("normal", 0.3, two)._sigma, [0.3, 0.3])
    with pytest.raises(ValueError, match="noise_type must be one of"):
        build_action_noise("pink", 0.3, PENDULUM)
    with pytest.raises(ValueError, match="noise_std_units must be one of"):
        build_action_noise("normal", 0.3, PENDULUM, "volts")
    with pytest.raises(ValueError, match="need noise_type: decaying-normal"):
        build_action_noise("normal", 0.3, PENDULUM, None, 0.99)
    with pytest.raises(ValueError, match="Box"):
        build_action_noise("normal", 0.3, spaces.Discrete(2))


def test_entry_to_kwargs_and_callbacks():
    entry = {
        "n_timesteps": 1000,
        "env_kwargs": {"max_episode_steps": 50},
        "policy": "MlpPolicy",
        "gamma": 0.9,
        "policy_kwargs": "dict(net_arch=[8])",
        "noise_type": "normal",
        "noise_std": 0.1,
        "callback": [
            "sb3_ad3.NoiseDecayCallback",
            {"stable_baselines3.common.callbacks.StopTrainingOnMaxEpisodes": {"max_episodes": 7}},
        ],
    }
    kwargs, callbacks = model_kwargs(entry, PENDULUM)
    assert set(kwargs) == {"policy", "gamma", "policy_kwargs", "action_noise"}
    assert kwargs["policy_kwargs"] == {"net_arch": [8]} and isinstance(kwargs["action_noise"], NormalActionNoise)
    assert isinstance(callbacks[0], NoiseDecayCallback) and callbacks[1].max_episodes == 7
    assert entry["policy_kwargs"] == "dict(net_arch=[8])"  # the entry is not changed
    assert build_callbacks(None) == [] and isinstance(
        build_callbacks("sb3_ad3.NoiseDecayCallback")[0], NoiseDecayCallback
    )
    with pytest.raises(ValueError, match="class path"):
        build_callbacks("NoiseDecayCallback")


def test_the_noise_callback_entry():
    """Table 1's noise as the shipped files write it: a NoiseDecayCallback entry, read as the noise keys."""
    noise = {"std": 10.0, "std_units": "action", "decay": 0.9995, "min_std": 0.2}
    entry = {"gamma": 0.9, "callback": [{"sb3_ad3.NoiseDecayCallback": noise}]}
    assert noise_keys(entry) == {
        "gamma": 0.9,
        "noise_type": "decaying-normal",
        "noise_std": 10.0,
        "noise_std_units": "action",
        "noise_decay": 0.9995,
        "noise_min_std": 0.2,
        "callback": "sb3_ad3.NoiseDecayCallback",
    }
    assert (
        "callback" not in noise_keys(entry, self_decaying=True) and entry["callback"][0]["sb3_ad3.NoiseDecayCallback"]
    )
    kwargs, callbacks = model_kwargs(entry, PENDULUM)
    made = NoiseDecayCallback(**noise).make_noise(PENDULUM)
    for built in (kwargs["action_noise"], made):
        assert np.allclose(built._initial_sigma, 5.0) and np.allclose(built._min_sigma, 0.1) and built._decay == 0.9995
    assert [type(callback) for callback in callbacks] == [NoiseDecayCallback]
    # in learn(): a model without noise gets the callback's, a model with one keeps it (a trial's, a resumed one)
    model = TD3("MlpPolicy", "Pendulum-v1", learning_starts=10, buffer_size=100, policy_kwargs={"net_arch": [8]})
    model.learn(20, callback=NoiseDecayCallback(**noise))
    assert isinstance(model.action_noise, DecayingNormalActionNoise) and model.action_noise.num_updates == 9
    own = model.action_noise
    model.learn(5, callback=NoiseDecayCallback(std=0.1), reset_num_timesteps=False)
    assert model.action_noise is own and np.allclose(own.sigma, 5.0 * 0.9995**14)
    with pytest.raises(ValueError, match="NoiseDecayCallback takes"):
        noise_keys({"callback": [{"sb3_ad3.NoiseDecayCallback": {"std": 1.0, "sigma": 2.0}}]})


def test_unbiased_algorithms():
    assert [learns_from_virtual_agents(cls) for cls in (AD3, UAD3, UDDPG, UTD3, TD3)] == [
        False,
        True,
        True,
        True,
        False,
    ]
    assert learns_from_virtual_agents(
        UDDPG("MlpPolicy", "Pendulum-v1", n_samples=4)
    ) and not learns_from_virtual_agents(object())
    from benchmarks.presets import UNBIASED

    assert UNBIASED == ("uad3", "uddpg", "utd3")


# --- paper_hyperparams ------------------------------------------------------------------------------------


def test_paper_hyperparams_build_table_1():
    env = make_train_env("Pendulum-v1")
    model = AD3("MlpPolicy", env, **paper_hyperparams("ad3", "Pendulum-v1", env))
    assert (model.gamma, model.tau, model.batch_size, model.learning_starts) == (0.9, 0.01, 200, 30_000)
    assert model.buffer_size == 30_000 and model.policy_kwargs["net_arch"] == [400, 300]
    assert np.allclose(model.action_noise._initial_sigma, 5.0) and model.action_noise._decay == 0.9995
    kwargs = paper_hyperparams("td3", "AD3/Maze1-v1")  # env made from the id, for its action space
    assert not {"n_timesteps", "env_kwargs", "policy", "callback", "noise_type"} & set(kwargs)
    assert np.allclose(kwargs["action_noise"]._initial_sigma, 10.0)  # 10 on actions in [-1, 1]
    assert paper_hyperparams("uad3", "AD3/Maze1-v1")["n_samples"] == 200
    with pytest.raises(ValueError, match=r"no hyperparameter file for 'sac'; it has \['ad3', 'ddpg'"):
        paper_hyperparams("sac", "Pendulum-v1")
    with pytest.raises(ValueError, match=r"hyperparams/ad3.yml has no entry for 'CartPole-v1'; its tasks: \["):
        paper_hyperparams("ad3", "CartPole-v1")


# --- the zoo and the benchmark runner build the same model --------------------------------------------------


def _hyperparameters(model):
    noise = model.action_noise
    return {
        "gamma": model.gamma,
        "tau": model.tau,
        "batch_size": model.batch_size,
        "learning_starts": model.learning_starts,
        "buffer_size": model.buffer_size,
        "net_arch": model.policy_kwargs["net_arch"],
        "lr": model.lr_schedule(1.0),
        "noise": (type(noise).__name__, noise._initial_sigma.tolist(), noise._min_sigma.tolist(), noise._decay),
        "policy_delay": getattr(model, "policy_delay", None),
        "target_policy_noise": getattr(model, "target_policy_noise", None),
        "weight": model.policy_kwargs.get("weight_net_arch"),
        "n_samples": getattr(model, "n_samples", None),
    }


@pytest.mark.parametrize("algorithm", ["ad3", "td3", "uad3"])
def test_zoo_and_benchmarks_build_the_same_model(tmp_path, algorithm):
    """RL-Zoo's own manager on the shipped file (the preset's changes as -params) and the benchmark runner on the
    preset's settings: the same model once learn() has started its callbacks (the entry's callback makes the
    noise in RL-Zoo; the runner builds it with the model)."""
    pytest.importorskip("rl_zoo3")
    import argparse

    from rl_zoo3.exp_manager import ExperimentManager

    import sb3_ad3.zoo  # noqa: F401  (registers the algorithms)
    from benchmarks.presets import PRESETS, run_settings
    from benchmarks.run import build_model as runner_model

    task = "Pendulum-v1"
    settings = run_settings(PRESETS["quick"], algorithm, task)
    overrides = {key: settings[key] for key in ("learning_starts",) if key in settings}
    overrides["policy_kwargs"] = settings["policy_kwargs"]
    exp = ExperimentManager(
        argparse.Namespace(),
        algorithm,
        task,
        str(tmp_path / "logs"),
        eval_freq=-1,
        seed=0,
        config=hyperparams_path(algorithm),
        hyperparams=overrides,
        verbose=0,
    )
    zoo_model, _ = exp.setup_experiment()
    for callback in exp.callbacks:
        callback.init_callback(zoo_model)  # what learn() does first
    runner, callbacks = runner_model(algorithm, task, settings, 0)
    assert _hyperparameters(zoo_model) == _hyperparameters(runner)
    assert _hyperparameters(runner)["net_arch"] == [64, 64]  # the preset's
    assert runner.learning_starts == (0 if algorithm == "uad3" else 1000) and runner.gamma == 0.9  # Table 1's
    assert [type(c) for c in exp.callbacks] == [NoiseDecayCallback]
    assert [type(c) for c in callbacks] == ([NoiseDecayCallback] if algorithm == "td3" else [])
    assert zoo_model.env.envs[0].spec.max_episode_steps == runner.env.envs[0].spec.max_episode_steps == 200


def test_benchmark_runner_needs_neither_optuna_nor_rl_zoo(tmp_path):
    """``benchmarks.run`` imported and run where optuna and rl_zoo3 cannot be imported."""
    script = textwrap.dedent(f"""
        import sys
        from importlib.abc import MetaPathFinder

        class Blocker(MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("optuna", "rl_zoo3"):
                    raise ModuleNotFoundError(f"No module named {{name!r}} (blocked)")
                return None

        sys.meta_path.insert(0, Blocker())
        import benchmarks.run as run

        status = run.main(["--preset", "tiny", "--algorithms", "td3", "--seeds", "0", "--out", {str(tmp_path)!r}])
        assert status == 0, status
        assert not {{"optuna", "rl_zoo3"}} & set(sys.modules), sorted(sys.modules)
        print("ok")
    """)
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    result = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.strip().endswith("ok")
    assert (tmp_path / "tiny" / "Pendulum-v1" / "td3__seed0.csv").is_file()


def test_the_builder_makes_the_runs_model():
    entry = load_entry("td3", "Pendulum-v1")
    model, callbacks = build_model(
        TD3, {**entry, "buffer_size": 100, "policy_kwargs": {"net_arch": [8]}}, make_train_env("Pendulum-v1"), seed=3
    )
    assert model.seed == 3 and model.buffer_size == 100 and model.policy_kwargs == {"net_arch": [8]}
    assert isinstance(callbacks[0], NoiseDecayCallback) and np.allclose(model.action_noise._initial_sigma, 5.0)
