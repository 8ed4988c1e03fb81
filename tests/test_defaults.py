"""Defaults: SB3's for the generic hyperparameters (a drop-in for TD3 and DDPG), Table 1's in the YAML files.

``AD3("MlpPolicy", env)`` must behave as ``TD3("MlpPolicy", env)`` wherever the two share a
hyperparameter: a user who swaps one for the other keeps gamma 0.99, not Table 1's ten-step
horizon. The paper's values live in ``hyperparams/*.yml``, which the zoo and the benchmark presets
read; they must still reach the models built from those files.
"""

import inspect
import sys
from pathlib import Path

import pytest
import torch as th
from stable_baselines3 import DDPG, TD3

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.presets import PRESETS, run_settings
from benchmarks.run import build_model
from sb3_ad3 import AD3, UAD3, UDDPG, UTD3

th.set_num_threads(1)

# Table 1's values shared by every task, written out here from the paper (not read from the package)
TABLE_1_SHARED = {"learning_rate": 0.001, "tau": 0.01, "gamma": 0.9}
TABLE_1_BATCH = 200  # "Batch" (DDPG, TD3, AD3) and "Sample" (UAD3, UDDPG: the virtual agents per iteration)
#: what every off-policy algorithm of SB3 has, and the unbiased ones fix (one update per iteration of N agents)
REPLAY_ONLY = ("buffer_size", "learning_starts", "batch_size", "train_freq", "gradient_steps", "n_steps")


def sb3_default(algo: type, name: str):
    return inspect.signature(algo.__init__).parameters[name].default


def test_ad3_defaults_are_td3s():
    model = AD3("MlpPolicy", "Pendulum-v1", device="cpu")
    assert model.gamma == sb3_default(TD3, "gamma") == 0.99
    assert model.tau == sb3_default(TD3, "tau")
    assert model.batch_size == sb3_default(TD3, "batch_size")
    assert model.learning_rate == sb3_default(TD3, "learning_rate")
    assert model.weight_learning_rate == model.learning_rate  # LR_lambda follows the learning rate
    for name in ("buffer_size", "learning_starts", "gradient_steps", "n_steps"):
        assert getattr(model, name) == sb3_default(TD3, name), name
    assert model.train_freq.frequency == sb3_default(TD3, "train_freq")
    # and what is AD3's own stays AD3's: Algorithm 1 updates the actor every iteration, no target smoothing
    assert (model.policy_delay, model.target_policy_noise) == (1, 0.0)
    assert (model.policy_delay, model.target_policy_noise) != (
        sb3_default(TD3, "policy_delay"),
        sb3_default(TD3, "target_policy_noise"),
    )


@pytest.mark.parametrize("algo, reference", [(UAD3, TD3), (UTD3, TD3), (UDDPG, DDPG), (UDDPG, TD3)])
def test_unbiased_defaults_are_sb3s(algo, reference):
    model = algo("MlpPolicy", "Pendulum-v1", device="cpu")
    for name in ("gamma", "tau", "learning_rate"):
        assert getattr(model, name) == sb3_default(reference, name), name
    assert model.gamma == 0.99
    # one iteration is Table 1's Sample of virtual agents, whatever TD3's batch size
    assert model.n_samples == model.batch_size == TABLE_1_BATCH


@pytest.mark.parametrize(
    "algorithm, task, preset",
    [
        ("ad3", "Pendulum-v1", "paper"),
        ("ad3-proof", "Pendulum-v1", "quick"),
        ("uad3", "AD3/Maze1-v1", "medium"),
        ("uddpg", "AD3/RobotArm2-v0", "quick"),
        ("utd3", "AD3/Maze3-v1", "wide"),
        ("td3", "AD3/CartPoleContinuous-v0", "medium"),
    ],
)
def test_presets_still_train_with_table_1(algorithm, task, preset):
    settings = run_settings(PRESETS[preset], algorithm, task)
    model, _ = build_model(algorithm, task, settings, seed=0)
    for name, value in TABLE_1_SHARED.items():
        assert getattr(model, name) == value, name
    assert model.batch_size == TABLE_1_BATCH
    if hasattr(model, "weight_learning_rate"):
        assert model.weight_learning_rate == TABLE_1_SHARED["learning_rate"]  # LR_lambda
