"""Optuna search spaces of AD3, UAD3, UDDPG and UTD3 for RL-Zoo's ``-optimize``.

Each algorithm has a sampler, ``sample_<algo>_params(trial, n_actions, n_envs, additional_args)``
(RL-Zoo's ``HYPERPARAMS_SAMPLER`` signature), and a converter, ``convert_<algo>_params(params)``
(RL-Zoo's ``HYPERPARAMS_CONVERTER``), which turns a trial's raw parameters into constructor
hyperparameters. The sampler is the converter plus the noise object, so a trial reloaded with
``--trial-id`` builds exactly the model that was tuned.

The spaces are centred on Table 1 (learning rates 1e-3, tau 0.01, gamma 0.9, batch 200,
Sample 200, Var_dr 0.9995). ``noise_std`` is tuned in SB3's scaled action space ([-1, 1]: a
fraction of the half-range of each action), so one space fits every task; Table 1's "Initial
variance" of 10.0 on an action range of +-1 is ``noise_std`` 10 there, on Pendulum (+-2) it is 5.
Each sampled trial prints its own noise (``Trial N: exploration noise ...``).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any

import numpy as np

from sb3_ad3.common.noise import DecayingNormalActionNoise

if TYPE_CHECKING:  # for the annotations only: this module does not import optuna
    import optuna

#: hidden layers of the actor and the critics, by name (the names RL-Zoo uses for TD3)
NET_ARCH: dict[str, list[int]] = {"small": [64, 64], "medium": [256, 256], "big": [400, 300]}
#: hidden layers of AD3's weight head lambda(s)
WEIGHT_NET_ARCH: dict[str, list[int]] = {"tiny": [32], "small": [64, 64], "medium": [256, 256]}


def _sample_common(trial: optuna.Trial) -> dict[str, Any]:
    """The search space shared by the three algorithms."""
    one_minus_gamma = trial.suggest_float("one_minus_gamma", 0.005, 0.2, log=True)  # gamma in [0.8, 0.995]
    trial.set_user_attr("gamma", 1.0 - one_minus_gamma)
    return {
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True),
        "tau": trial.suggest_float("tau", 1e-3, 0.05, log=True),
        "one_minus_gamma": one_minus_gamma,
        "net_arch": trial.suggest_categorical("net_arch", list(NET_ARCH)),
        "noise_std": trial.suggest_float("noise_std", 0.05, 10.0, log=True),
        "noise_decay": trial.suggest_categorical("noise_decay", [0.999, 0.9995, 0.9999, 1.0]),
    }


def _sample_weight_head(trial: optuna.Trial) -> dict[str, Any]:
    """LR_lambda and the options of the weight head (AD3 and UAD3)."""
    return {
        "weight_learning_rate": trial.suggest_float("weight_learning_rate", 1e-4, 3e-3, log=True),
        "weight_net_arch": trial.suggest_categorical("weight_net_arch", list(WEIGHT_NET_ARCH)),
        "weight_type": trial.suggest_categorical("weight_type", ["state", "scalar"]),
        "weight_squash": trial.suggest_categorical("weight_squash", ["clip", "sigmoid"]),
    }


def _convert_common(params: dict[str, Any]) -> dict[str, Any]:
    """Raw trial parameters -> hyperparameters, with the noise as YAML-style keys for the zoo's preprocessing."""
    hyperparams = dict(params)
    hyperparams["gamma"] = 1.0 - hyperparams.pop("one_minus_gamma")
    policy_kwargs: dict[str, Any] = {"net_arch": list(NET_ARCH[hyperparams.pop("net_arch")])}
    if "weight_net_arch" in hyperparams:
        policy_kwargs["weight_net_arch"] = list(WEIGHT_NET_ARCH[hyperparams.pop("weight_net_arch")])
    for key in ("weight_type", "weight_squash"):
        if key in hyperparams:
            policy_kwargs[key] = hyperparams.pop(key)
    hyperparams["policy_kwargs"] = policy_kwargs
    hyperparams["noise_type"] = "decaying-normal"
    hyperparams["noise_std_units"] = "scaled"  # overrides the "action" units of our YAML files
    hyperparams["noise_min_std"] = None  # and a floor the YAML entry might set
    return hyperparams


def trial_noise_line(trial: optuna.Trial, description: str) -> str:
    return f"Trial {trial.number}: exploration noise {description}"


def print_line(line: str) -> None:
    """One write per line: the trials of ``--n-jobs K`` run in threads and would interleave print's parts."""
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


def _with_noise_object(hyperparams: dict[str, Any], n_actions: int, trial: optuna.Trial) -> dict[str, Any]:
    """What the sampler hands to the constructor: the noise keys replaced by the noise itself."""
    hyperparams = dict(hyperparams)
    std = hyperparams.pop("noise_std")
    decay = hyperparams.pop("noise_decay")
    noise = f"decaying-normal, std {std:.3g} in scaled units (a fraction of the half-range); std x {decay:g} per update"
    print_line(trial_noise_line(trial, noise))
    del hyperparams["noise_type"], hyperparams["noise_std_units"], hyperparams["noise_min_std"]
    hyperparams["action_noise"] = DecayingNormalActionNoise(sigma=np.full(n_actions, std), decay=decay)
    return hyperparams


def convert_ad3_params(params: dict[str, Any]) -> dict[str, Any]:
    return _convert_common(params)


def convert_uad3_params(params: dict[str, Any]) -> dict[str, Any]:
    return _convert_common(params)


def convert_uddpg_params(params: dict[str, Any]) -> dict[str, Any]:
    return _convert_common(params)


def convert_utd3_params(params: dict[str, Any]) -> dict[str, Any]:
    return _convert_common(params)


def sample_ad3_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """AD3: the shared space, the weight head, and the minibatch size (Table 1 "Batch" = 200).
    The replay memory and learning_starts stay those of the YAML entry (or ``-params``)."""
    params = {
        **_sample_common(trial),
        **_sample_weight_head(trial),
        "batch_size": trial.suggest_categorical("batch_size", [64, 128, 200, 256, 512]),
    }
    return _with_noise_object(convert_ad3_params(params), n_actions, trial)


def sample_uad3_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """UAD3: the shared space, the weight head, and the number of virtual agents (Table 1 "Sample" = 200).
    ``n_timesteps`` counts transitions, so a trial with fewer agents gets more updates."""
    params = {
        **_sample_common(trial),
        **_sample_weight_head(trial),
        "n_samples": trial.suggest_categorical("n_samples", [50, 100, 200, 400]),
    }
    return _with_noise_object(convert_uad3_params(params), n_actions, trial)


def sample_uddpg_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """UDDPG: the shared space and the number of virtual agents (no weight head)."""
    params = {**_sample_common(trial), "n_samples": trial.suggest_categorical("n_samples", [50, 100, 200, 400])}
    return _with_noise_object(convert_uddpg_params(params), n_actions, trial)


def sample_utd3_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """UTD3: as UDDPG (TD3's policy_delay and target smoothing stay those of the YAML entry)."""
    params = {**_sample_common(trial), "n_samples": trial.suggest_categorical("n_samples", [50, 100, 200, 400])}
    return _with_noise_object(convert_utd3_params(params), n_actions, trial)


SAMPLERS = {
    "ad3": sample_ad3_params,
    "uad3": sample_uad3_params,
    "uddpg": sample_uddpg_params,
    "utd3": sample_utd3_params,
}
CONVERTERS = {
    "ad3": convert_ad3_params,
    "uad3": convert_uad3_params,
    "uddpg": convert_uddpg_params,
    "utd3": convert_utd3_params,
}
