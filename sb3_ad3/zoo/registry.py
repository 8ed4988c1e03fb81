"""Our algorithms, samplers and experiment manager plugged into RL-Zoo's tables (:func:`register`), and the
loading of our models by ``enjoy``/``record_video`` (:func:`inference_loading`)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from sb3_ad3.common.yaml_entry import is_unbiased
from sb3_ad3.zoo.config import BASELINE_ALGOS, OUR_NOISE_KEYS, PAPER_ALGOS
from sb3_ad3.zoo.samplers import CONVERTERS, SAMPLERS, print_line, trial_noise_line

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm


def register() -> None:
    """Make ad3, uad3, uddpg and utd3 RL-Zoo algorithms: ``ALGOS``, ``HYPERPARAMS_SAMPLER``,
    ``HYPERPARAMS_CONVERTER``; and let RL-Zoo's ``train`` use our experiment manager. Idempotent."""
    import rl_zoo3.exp_manager
    import rl_zoo3.train
    from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
    from rl_zoo3.utils import ALGOS

    from sb3_ad3.zoo.manager import ZooExperimentManager
    from sb3_ad3.zoo.tuning import VirtualAgentsTrialEvalCallback

    # One dict each, shared by every RL-Zoo module that imported it
    ALGOS.update(PAPER_ALGOS)
    HYPERPARAMS_SAMPLER.update(SAMPLERS)
    HYPERPARAMS_CONVERTER.update(CONVERTERS)
    for algo in BASELINE_ALGOS:
        HYPERPARAMS_SAMPLER[algo] = _trial_without_noise_has_no_noise(HYPERPARAMS_SAMPLER[algo])
        HYPERPARAMS_CONVERTER[algo] = _trial_noise_replaces_yaml_noise(HYPERPARAMS_CONVERTER[algo])
    rl_zoo3.train.ExperimentManager = ZooExperimentManager  # type: ignore[misc]
    rl_zoo3.exp_manager.TrialEvalCallback = VirtualAgentsTrialEvalCallback  # type: ignore[misc]


def _trial_noise_replaces_yaml_noise(convert: Any) -> Any:
    """RL-Zoo's converter for td3/ddpg, reloading a trial (``--trial-id``): the trial's noise (RL-Zoo's
    noise_type and noise_std, in scaled units) replaces the YAML's whole, our noise keys included."""
    if getattr(convert, "_sb3_ad3", False):
        return convert

    def converter(params: dict[str, Any]) -> dict[str, Any]:
        hyperparams = convert(params)
        if "noise_type" in hyperparams:
            hyperparams.update(dict.fromkeys(OUR_NOISE_KEYS))
        return hyperparams

    converter._sb3_ad3 = True  # type: ignore[attr-defined]
    converter.__wrapped__ = convert  # type: ignore[attr-defined]
    return converter


def _trial_without_noise_has_no_noise(sample: Any) -> Any:
    """RL-Zoo's td3/ddpg sampler, tuning: a trial with noise_type None runs without noise (RL-Zoo keeps
    the YAML's noise then, while a reload of the trial has none)."""
    if getattr(sample, "_sb3_ad3", False):
        return sample

    def sampler(trial: Any, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
        hyperparams = sample(trial, n_actions, n_envs, additional_args)
        if "noise_type" in trial.params:
            hyperparams.setdefault("action_noise", None)
            noise_type = trial.params["noise_type"]
            description = (
                "none"
                if noise_type is None
                else f"{noise_type}, std {trial.params['noise_std']:.3g} in scaled units (a fraction of the half-range)"
            )
            print_line(trial_noise_line(trial, description))
        return hyperparams

    sampler._sb3_ad3 = True  # type: ignore[attr-defined]
    sampler.__wrapped__ = sample  # type: ignore[attr-defined]
    return sampler


class _InferenceLoader:
    """Stands in for an algorithm class in ``ALGOS`` while ``enjoy``/``record_video`` run: ``load``
    with a replay buffer of one transition (RL-Zoo does this only for the algorithms it lists)."""

    def __init__(self, algo_class: type[BaseAlgorithm]) -> None:
        self.algo_class = algo_class

    def load(self, path: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("buffer_size", 1)
        kwargs.setdefault("optimize_memory_usage", False)
        return self.algo_class.load(path, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.algo_class, name)


@contextlib.contextmanager
def inference_loading() -> Iterator[None]:
    """Within this block, ``ALGOS[name].load`` of our replay-buffer algorithms passes ``buffer_size=1``
    (the unbiased ones have no replay memory)."""
    from rl_zoo3.utils import ALGOS

    swapped = {name: cls for name, cls in PAPER_ALGOS.items() if not is_unbiased(cls)}
    for name, cls in swapped.items():
        ALGOS[name] = _InferenceLoader(cls)  # type: ignore[assignment]
    try:
        yield
    finally:
        ALGOS.update(swapped)
