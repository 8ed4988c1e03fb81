"""Optuna search spaces of AD3, UAD3, UDDPG and UTD3 for RL-Zoo's ``-optimize``.

Each algorithm has a sampler, ``SAMPLERS[algo](trial, n_actions, n_envs, additional_args)`` (RL-Zoo's
``HYPERPARAMS_SAMPLER``), and a converter, ``CONVERTERS[algo](params)`` (``HYPERPARAMS_CONVERTER``),
which turns a trial's raw parameters into the hyperparameters of a file entry, so that ``--trial-id`` rebuilds
the model that was tuned: the trial's noise as the entry's ``callback:`` ``sb3_ad3.NoiseDecayCallback``
(the sampler hands the constructor the noise itself).

The spaces are centred on Table 1 (learning rates 1e-3, tau 0.01, gamma 0.9, batch 200, Var_dr 0.9995).
``noise_std`` is tuned in SB3's scaled action space ([-1, 1]: a fraction of the half-range of each action), so
one space fits every task; Table 1's "Initial variance" of 10.0 on an action range of +-1 is ``noise_std`` 10
there, on Pendulum (+-2) it is 5. Each trial prints its noise (``Trial N: exploration noise ...``). UAD3, UDDPG
and UTD3 keep the file's ``n_samples``: RL-Zoo counts ``--n-evaluations`` in callback calls, one per
iteration of ``n_samples`` timesteps for them, so a fixed ``n_samples`` makes the evaluations of every trial
the same (``sb3-ad3-zoo`` asks for ``--n-evaluations`` as a multiple of it).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any

import numpy as np

from sb3_ad3.common.noise import DecayingNormalActionNoise
from sb3_ad3.common.yaml_entry import NOISE_CALLBACKS

if TYPE_CHECKING:  # for the annotations only: this module does not import optuna
    import optuna

#: hidden layers of the actor and the critics, by name (the names RL-Zoo uses for TD3)
NET_ARCH: dict[str, list[int]] = {"small": [64, 64], "medium": [256, 256], "big": [400, 300]}
#: hidden layers of AD3's weight head lambda(s)
WEIGHT_NET_ARCH: dict[str, list[int]] = {"tiny": [32], "small": [64, 64], "medium": [256, 256]}


def _sample(trial: optuna.Trial, weight_head: bool) -> dict[str, Any]:
    """The space shared by the four algorithms, and the weight head's (AD3 and UAD3)."""
    params = {
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True),
        "tau": trial.suggest_float("tau", 1e-3, 0.05, log=True),
        "one_minus_gamma": trial.suggest_float("one_minus_gamma", 0.005, 0.2, log=True),  # gamma in [0.8, 0.995]
        "net_arch": trial.suggest_categorical("net_arch", list(NET_ARCH)),
        "noise_std": trial.suggest_float("noise_std", 0.05, 10.0, log=True),
        "noise_decay": trial.suggest_categorical("noise_decay", [0.999, 0.9995, 0.9999, 1.0]),
    }
    if weight_head:
        params["weight_learning_rate"] = trial.suggest_float("weight_learning_rate", 1e-4, 3e-3, log=True)
        params["weight_net_arch"] = trial.suggest_categorical("weight_net_arch", list(WEIGHT_NET_ARCH))
        params["weight_type"] = trial.suggest_categorical("weight_type", ["state", "scalar"])
        params["weight_squash"] = trial.suggest_categorical("weight_squash", ["clip", "sigmoid"])
    return params


def _convert(params: dict[str, Any]) -> dict[str, Any]:
    """Raw trial parameters -> hyperparameters of an entry, the noise as its ``callback:``."""
    hyperparams = dict(params)
    hyperparams["gamma"] = 1.0 - hyperparams.pop("one_minus_gamma")
    policy_kwargs: dict[str, Any] = {"net_arch": list(NET_ARCH[hyperparams.pop("net_arch")])}
    if "weight_net_arch" in hyperparams:
        policy_kwargs["weight_net_arch"] = list(WEIGHT_NET_ARCH[hyperparams.pop("weight_net_arch")])
    for key in ("weight_type", "weight_squash"):
        if key in hyperparams:
            policy_kwargs[key] = hyperparams.pop(key)
    hyperparams["policy_kwargs"] = policy_kwargs
    noise = {"std": hyperparams.pop("noise_std"), "decay": hyperparams.pop("noise_decay")}  # scaled, no floor
    hyperparams["callback"] = [{NOISE_CALLBACKS[0]: noise}]
    return hyperparams


def _for_the_constructor(hyperparams: dict[str, Any], n_actions: int, trial: optuna.Trial) -> dict[str, Any]:
    """What the sampler hands to the constructor: the noise itself in place of the callback."""
    hyperparams = dict(hyperparams)
    ((_, noise),) = hyperparams.pop("callback")[0].items()
    std, decay = noise["std"], noise["decay"]
    sys.stdout.write(  # one write: the trials of --n-jobs K run in threads, print would interleave its parts
        f"Trial {trial.number}: exploration noise decaying-normal, std {std:.3g} in scaled units "
        f"(a fraction of the half-range); std x {decay:g} per update\n"
    )
    hyperparams["action_noise"] = DecayingNormalActionNoise(sigma=np.full(n_actions, std), decay=decay)
    return hyperparams


def _sampler(weight_head: bool, batch_size: bool) -> Any:
    """A sampler: the shared space, the weight head (AD3 and UAD3), the minibatch size (AD3, Table 1's Batch
    200). The replay memory, learning_starts, ``n_samples`` and UTD3's delay and smoothing stay the entry's."""

    def sample(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
        params = _sample(trial, weight_head)
        if batch_size:
            params["batch_size"] = trial.suggest_categorical("batch_size", [64, 128, 200, 256, 512])
        return _for_the_constructor(_convert(params), n_actions, trial)

    return sample


SAMPLERS = {"ad3": _sampler(True, True), "uad3": _sampler(True, False), "uddpg": _sampler(False, False)}
SAMPLERS["utd3"] = SAMPLERS["uddpg"]
CONVERTERS = dict.fromkeys(SAMPLERS, _convert)
