"""``-optimize``: the study's size before it starts, the worker of each trial, the best trial's command, and
the trial evaluations of the unbiased algorithms (a mixin of :class:`sb3_ad3.zoo.manager.ZooExperimentManager`)."""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import os
import socket
import sys
from collections.abc import Callable, Collection, Sequence
from typing import TYPE_CHECKING, Any, cast

from rl_zoo3.callbacks import TrialEvalCallback
from rl_zoo3.exp_manager import ExperimentManager
from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER
from rl_zoo3.utils import ALGOS
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_ad3.common.yaml_entry import is_unbiased
from sb3_ad3.zoo import sizing
from sb3_ad3.zoo.checkpointing import save_best_model_atomically
from sb3_ad3.zoo.config import train_command


class StudyMixin(ExperimentManager):
    """The Optuna side of the experiment manager: RL-Zoo's ``ExperimentManager``, whose attributes it uses,
    with the study's size, trial workers and best trial's command; the manager's ``_print_estimate``."""

    #: the study of the last trial run (set by the manager's ``__init__``; None before any trial)
    _study: Any

    if TYPE_CHECKING:  # the manager's (sb3_ad3.zoo.manager.ZooExperimentManager)

        def _print_estimate(
            self, model: Any, size: sizing.RunSize, line: Callable[[sizing.Rates], str]
        ) -> sizing.Rates | None: ...

    def announce_study(self) -> None:
        """Before ``-optimize``: each trial's size and, from a probe of the file's settings, its duration."""
        if not issubclass(ALGOS[self.algo], OffPolicyAlgorithm):
            return
        env = self.create_envs(1, no_log=True)
        eval_env = self.create_envs(1, eval_env=True)
        with sizing.preserved_random_state():
            model = ALGOS[self.algo](env=env, seed=self.seed, verbose=0, device=self.device, **self._hyperparams)
        n_evaluations = self.n_evaluations or 1
        size = sizing.run_size(
            model,
            self.n_timesteps,
            max(self.n_timesteps // n_evaluations, 1),
            self.n_eval_episodes,
            sizing.episode_limit(eval_env),
            None if is_unbiased(model) else sizing.episode_limit(env),
        )
        if is_unbiased(model):  # TrialEvalCallback counts iterations for them (below)
            size = dataclasses.replace(size, evaluations=n_evaluations)
        eval_env.close()
        trials = f"{self.n_trials} trials" + (f", {self.n_jobs} at a time" if self.n_jobs > 1 else "")
        print(f"Study: {trials}; each trial (the file's settings, trials sample their own): {size.describe()}")

        def line(rates: sizing.Rates) -> str:
            per_trial = sum(rates.estimate(size))
            return (
                f"Estimated duration: {rates.describe(size)} per trial; {self.n_trials} trials about "
                f"{sizing.format_duration(per_trial * self.n_trials)} one at a time"
            )

        self._print_estimate(model, size, line)
        if model.env is not None:
            model.env.close()

    def objective(self, trial: Any) -> float:
        # Which worker ran the trial (several machines may share one RDB storage)
        trial.set_user_attr("worker", f"{socket.gethostname()}:{os.getpid()}")
        self._study = trial.study
        return super().objective(trial)

    def hyperparameters_optimization(self) -> None:
        self.announce_study()
        super().hyperparameters_optimization()
        study = self._study
        if study is None:
            return
        try:
            best = study.best_trial
        except ValueError:
            return
        print(f"Best trial number: {best.number} (value {best.value})")
        if self.storage is None:
            print(
                "The study was in memory and ends here. To train with its best trial, run it with a storage "
                "(e.g. --storage logs/study.log --study-name study): it then prints that command."
            )
            return
        typed = getattr(self, "command_argv", None)  # the front end's; RL-Zoo's own train: sys.argv
        argv = sys.argv[1:] if typed is None else typed
        convert = HYPERPARAMS_CONVERTER.get(self.algo)
        trial_hyperparams = dict(best.params if convert is None else convert(best.params))
        evaluation = self.study_evaluation(trial_hyperparams)
        argv = trial_train_argv(argv, self.storage, study.study_name, best.number, set(trial_hyperparams), evaluation)
        print(f"Train with it: {train_command(argv)}")
        print(
            f"(it evaluates as the trials were: {self.n_evaluations or 1} x {evaluation[1]} episodes; "
            "leave out its --eval-freq and --eval-episodes for the defaults)"
        )

    def study_evaluation(self, trial_hyperparams: dict[str, Any]) -> tuple[int, int]:
        """``(--eval-freq, --eval-episodes)`` of a ``train`` run that evaluates as the study's trials were:
        ``n_evaluations`` times in the run, ``n_eval_episodes`` episodes each. ``--eval-freq`` counts
        timesteps, iterations (of the trial's ``n_samples``) for UAD3/UDDPG/UTD3."""
        eval_freq = max(int(self.n_timesteps / (self.n_evaluations or 1)), 1)
        algorithm = ALGOS[self.algo]
        if is_unbiased(algorithm):
            default = inspect.signature(algorithm).parameters["n_samples"].default
            n_samples = int(trial_hyperparams.get("n_samples", self._hyperparams.get("n_samples", default)))
            eval_freq = max(eval_freq // n_samples, 1)
        return eval_freq, self.n_eval_episodes


#: RL-Zoo's options of ``-optimize`` alone (the study, not the runs), with whether each takes a value
_STUDY_OPTIONS = {
    ("-optimize", "--optimize-hyperparameters"): False,
    ("--no-optim-plots",): False,
    ("--n-trials",): True,
    ("--max-total-trials",): True,
    ("--n-jobs",): True,
    ("--sampler",): True,
    ("--pruner",): True,
    ("--n-startup-trials",): True,
    ("--n-evaluations",): True,
    ("--optimization-log-path",): True,
    ("--storage",): True,
    ("--study-name",): True,
    ("--trial-id",): True,
}


def trial_train_argv(
    argv: Sequence[str],
    storage: str,
    study_name: str,
    trial_id: int,
    trial_keys: Collection[str] = (),
    evaluation: tuple[int, int] | None = None,
) -> list[str]:
    """``train``'s arguments that train a study's trial as it was tuned: the ``-optimize`` command's own
    (``-n``, ``-params``, ``--env-kwargs``, ``--conf-file``, ...: everything that made the trials what they
    were), less the options of the study alone, with ``--storage``, ``--study-name`` and ``--trial-id``.

    ``-params`` entries for keys the trial sets (``trial_keys``, its converted parameters) are left out: in
    the study the sampled value replaced them, while on a reload ``-params`` would override the trial's.
    ``evaluation``, ``(eval_freq, eval_episodes)``: the trials' evaluations (:meth:`StudyMixin.study_evaluation`)
    as ``--eval-freq`` and ``--eval-episodes``, in place of the command's own.
    """
    parser = argparse.ArgumentParser(add_help=False)  # abbreviations as RL-Zoo's parser takes them
    for names, takes_value in _STUDY_OPTIONS.items():
        parser.add_argument(*names, action="store" if takes_value else "store_true")
    parser.add_argument("-params", "--hyperparams", nargs="+", default=None)
    if evaluation is not None:
        parser.add_argument("--eval-freq")
        parser.add_argument("--eval-episodes")
    options, rest = parser.parse_known_args(list(argv))
    params = [item for item in options.hyperparams or [] if item.split(":", 1)[0] not in trial_keys]
    evaluates = [] if evaluation is None else ["--eval-freq", str(evaluation[0]), "--eval-episodes", str(evaluation[1])]
    return [
        *rest,
        *(["-params", *params] if params else []),
        *evaluates,
        "--storage",
        storage,
        "--study-name",
        study_name,
        "--trial-id",
        str(trial_id),
    ]


class VirtualAgentsTrialEvalCallback(TrialEvalCallback):
    """RL-Zoo's trial evaluation, with its frequency counted in iterations for UAD3/UDDPG/UTD3, and its best
    model written whole.

    ``-optimize`` sets ``eval_freq = n_timesteps / n_evaluations`` assuming one callback call per
    timestep; the unbiased algorithms call callbacks once per iteration of ``n_samples`` timesteps.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        save_best_model_atomically(self)

    def _init_callback(self) -> None:
        super()._init_callback()
        if is_unbiased(self.model):
            n_samples: int = cast(Any, self.model).n_samples  # a VirtualAgentsMixin's
            self.eval_freq = max(self.eval_freq // n_samples, 1)
