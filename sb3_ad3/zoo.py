"""RL-Zoo front end: AD3, UAD3 and UDDPG as RL-Zoo algorithms, with the paper's Table 1 as YAML.

    sb3-ad3-zoo train --algo ad3 --env Pendulum-v1                 # Table 1 settings, the paper's evaluation
    sb3-ad3-zoo train --algo uad3 --env AD3/Maze1-v1 -n 200000
    sb3-ad3-zoo train --algo td3 --env AD3/RobotArm3-v0            # the baseline, also from Table 1
    sb3-ad3-zoo train --algo ad3 --env Pendulum-v1 -optimize --n-trials 50 --n-jobs 2
    sb3-ad3-zoo enjoy --algo ad3 --env Pendulum-v1 --no-render
    sb3-ad3-zoo record_video --algo ad3 --env Pendulum-v1 -n 200
    sb3-ad3-zoo plot_from_file | plot_train | all_plots ...          # RL-Zoo's plotting scripts
    python -m sb3_ad3.zoo ...                                       # the same

Every command is RL-Zoo's own (``rl_zoo3.train``, ``rl_zoo3.enjoy``, ...), with every option it
has; this module only registers our algorithms, samplers and hyperparameter files, and adds:

- Default hyperparameters: ``hyperparams/<algo>.yml`` of this package for ad3, uad3, uddpg, and
  for td3/ddpg when the env is one of the paper's tasks (else RL-Zoo's own files). An explicit
  ``--conf-file`` wins; ``--conf-file paper`` and ``--conf-file zoo`` pick ours or RL-Zoo's.
- The paper's evaluation protocol as default on its tasks: ``--eval-freq 500 --eval-episodes 100``
  and evaluation episodes of at most Table 1's Runout steps (``max_episode_steps`` of the eval env).
- Exploration noise ``noise_type: decaying-normal`` (:class:`sb3_ad3.DecayingNormalActionNoise`)
  with ``noise_std``, ``noise_std_units`` (``scaled`` as RL-Zoo, or ``action``), ``noise_decay``,
  ``noise_min_std``; ``noise_std_units: action`` works for RL-Zoo's ``normal`` and
  ``ornstein-uhlenbeck`` too.
- Fixes on our side for RL-Zoo rough edges: models of our replay-buffer algorithms are loaded
  with ``buffer_size=1`` by ``enjoy``/``record_video``; an Optuna trial with ``noise_type: None``
  reloads; ``--trial-id 0`` loads trial 0 (RL-Zoo skips a falsy id); ``-optimize`` evaluates
  UAD3/UDDPG ``--n-evaluations`` times (their callbacks run once per iteration, not per timestep).

See docs/zoo.md.
"""

from __future__ import annotations

import argparse
import contextlib
import inspect
import os
import runpy
import socket
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

import sb3_ad3.hyperparams
from sb3_ad3 import AD3, UAD3, UDDPG, DecayingNormalActionNoise
from sb3_ad3.common.virtual_agents import VirtualAgentsMixin
from sb3_ad3.envs import EVAL_MAX_EPISODE_STEPS
from sb3_ad3.zoo_samplers import CONVERTERS, SAMPLERS

#: our algorithms, under the names RL-Zoo's ``--algo`` takes
PAPER_ALGOS: dict[str, type] = {"ad3": AD3, "uad3": UAD3, "uddpg": UDDPG}
#: SB3 algorithms the paper compares with, for which we ship Table 1 files too
BASELINE_ALGOS: tuple[str, ...] = ("td3", "ddpg")
#: the paper's tasks (Table 1 has a Runout for each)
PAPER_ENV_IDS: tuple[str, ...] = tuple(EVAL_MAX_EPISODE_STEPS)
#: the paper's evaluation protocol: every 500 updates, 100 test episodes
PAPER_EVAL_FREQ = 500
PAPER_EVAL_EPISODES = 100
#: folder of our YAML files (installed as the package ``sb3_ad3.hyperparams``)
HYPERPARAMS_DIR = Path(sb3_ad3.hyperparams.__file__).resolve().parent

NOISE_UNITS = ("scaled", "action")
# Our noise keys, beside RL-Zoo's noise_type and noise_std
OUR_NOISE_KEYS = ("noise_std_units", "noise_decay", "noise_min_std")
# Algorithms that decay a DecayingNormalActionNoise themselves; others need sb3_ad3.NoiseDecayCallback
_SELF_DECAYING = tuple(PAPER_ALGOS)
_COMMANDS = ("train", "enjoy", "record_video", "plot_train", "plot_from_file", "all_plots")


def hyperparams_path(algo: str) -> str:
    """Path of our YAML file for ``algo`` (ad3, uad3, uddpg, td3, ddpg)."""
    path = HYPERPARAMS_DIR / f"{algo}.yml"
    if not path.is_file():
        raise ValueError(f"sb3_ad3 ships no hyperparameter file for {algo!r}; it has {sorted(_shipped_algos())}")
    return str(path)


def _shipped_algos() -> list[str]:
    return [path.stem for path in HYPERPARAMS_DIR.glob("*.yml")]


def resolve_config(algo: str, env_id: str, conf_file: str | None) -> tuple[str | None, bool]:
    """Which hyperparameter file ``train`` reads: ``(path or None for RL-Zoo's default, is it ours)``.

    - an explicit ``--conf-file`` is used as given; ``paper`` means our file, ``zoo`` RL-Zoo's;
    - otherwise ours for ad3/uad3/uddpg, and for td3/ddpg when ``env_id`` is one of the paper's tasks.
    """
    if conf_file == "paper":
        return hyperparams_path(algo), True
    if conf_file == "zoo":
        return None, False
    if conf_file is not None:
        return conf_file, False
    if algo in PAPER_ALGOS or (algo in BASELINE_ALGOS and env_id in PAPER_ENV_IDS):
        return hyperparams_path(algo), True
    return None, False


def uses_paper_protocol(algo: str, env_id: str, conf_file: str | None) -> bool:
    """The paper's evaluation protocol is the default on its tasks for our algorithms, and for the
    baselines when they run with our file."""
    if env_id not in PAPER_ENV_IDS:
        return False
    return algo in PAPER_ALGOS or (algo in BASELINE_ALGOS and resolve_config(algo, env_id, conf_file)[1])


def _warn(message: str) -> None:
    """Warnings of the front end, on stderr (RL-Zoo reports on stdout)."""
    print(f"Warning: {message}", file=sys.stderr)


def _half_range(action_space: spaces.Space) -> np.ndarray:
    if not isinstance(action_space, spaces.Box):
        raise ValueError(f"noise_std_units: action needs a Box action space, got {action_space}")
    half_range = (action_space.high.astype(np.float64) - action_space.low.astype(np.float64)) / 2.0
    if not np.all(np.isfinite(half_range)):
        raise ValueError("noise_std_units: action needs a bounded action space")
    return half_range


# ``rl_zoo3`` is imported lazily (it is the optional ``zoo`` extra); the classes that extend it are
# built on first use by ``_zoo_classes``.
_CLASSES: dict[str, type] = {}


def decaying_noise(
    std: Any, action_space: spaces.Space, units: str = "scaled", decay: float | None = None, min_std: Any = None
) -> DecayingNormalActionNoise:
    """The :class:`DecayingNormalActionNoise` of a hyperparameter entry with ``noise_type: decaying-normal``:
    ``noise_std`` in ``units`` ("action": the env's action units, Table 1's convention; "scaled": SB3's [-1, 1]),
    ``noise_decay`` (Var_dr) and ``noise_min_std``."""
    if units not in NOISE_UNITS:
        raise ValueError(f"noise_std_units must be one of {NOISE_UNITS}, got {units!r}")
    if not isinstance(action_space, spaces.Box):
        raise ValueError(f"Action noise needs a Box action space, got {action_space}")
    kwargs: dict[str, Any] = {} if decay is None else {"decay": float(decay)}
    if min_std is not None:
        kwargs["min_sigma"] = min_std
    if units == "action":  # Table 1's "Initial variance": a std in the env's action units
        return DecayingNormalActionNoise(sigma=std, action_space=action_space, **kwargs)
    return DecayingNormalActionNoise(sigma=np.broadcast_to(std, action_space.shape).astype(np.float64), **kwargs)


def _zoo_classes() -> dict[str, type]:
    if _CLASSES:
        return _CLASSES
    from rl_zoo3.callbacks import TrialEvalCallback
    from rl_zoo3.exp_manager import ExperimentManager
    from rl_zoo3.utils import SimpleLinearSchedule

    class ZooExperimentManager(ExperimentManager):
        """RL-Zoo's ``ExperimentManager`` with our defaults and preprocessing (see the module docstring)."""

        def __init__(self, *args: Any, **kwargs: Any) -> None:
            bound = inspect.signature(ExperimentManager.__init__).bind(self, *args, **kwargs)
            bound.apply_defaults()
            arguments = bound.arguments
            algo, env_id = arguments["algo"], arguments["env_id"]
            config, self.paper_config = resolve_config(algo, env_id, arguments["config"])
            self.paper_protocol = uses_paper_protocol(algo, env_id, arguments["config"])
            arguments["config"] = config
            # Evaluation episodes at most Runout steps, unless the user set the eval env's limit
            user_eval_kwargs = arguments["eval_env_kwargs"] or {}
            self._eval_max_episode_steps = (
                EVAL_MAX_EPISODE_STEPS[env_id]
                if self.paper_protocol and "max_episode_steps" not in user_eval_kwargs
                else None
            )
            self._study: Any = None
            super().__init__(*bound.args[1:], **bound.kwargs)
            # RL-Zoo loads a trial only when ``trial_id`` is truthy: load trial 0 here, with the same
            # precedence (YAML < trial < -params).
            if self.trial_id == 0 and self.storage and self.study_name:
                print("Loading from Optuna study (trial 0)...")
                trial_params = self.load_trial(self.storage, self.study_name, 0)
                self.custom_hyperparams = {**trial_params, **(self.custom_hyperparams or {})}

        def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False) -> Any:
            if eval_env and self._eval_max_episode_steps is not None:
                # A copy: without --eval-env-kwargs, RL-Zoo shares the training env's kwargs dict
                self.eval_env_kwargs = {**self.eval_env_kwargs, "max_episode_steps": self._eval_max_episode_steps}
            return super().create_envs(n_envs, eval_env=eval_env, no_log=no_log)

        def _preprocess_hyperparams(self, hyperparams: dict[str, Any]) -> Any:
            if isinstance(hyperparams.get("weight_learning_rate"), str):  # "lin_0.001" as RL-Zoo's learning_rate
                hyperparams["weight_learning_rate"] = SimpleLinearSchedule(
                    float(hyperparams["weight_learning_rate"].split("_")[1])
                )
            result = super()._preprocess_hyperparams(hyperparams)
            self._warn_if_no_updates(result[0])
            return result

        def _warn_if_no_updates(self, hyperparams: dict[str, Any]) -> None:
            learning_starts = hyperparams.get("learning_starts")
            if self.algo in PAPER_ALGOS and "n_samples" in inspect.signature(PAPER_ALGOS[self.algo]).parameters:
                n_samples = hyperparams.get("n_samples", 200)
                if self.n_timesteps < n_samples:
                    _warn(
                        f"n_timesteps={self.n_timesteps} is less than one iteration of {self.algo} "
                        f"(n_samples={n_samples} transitions): no update will happen"
                    )
            elif isinstance(learning_starts, int) and self.n_timesteps <= learning_starts:
                _warn(
                    f"n_timesteps={self.n_timesteps} <= learning_starts={learning_starts} (Table 1: learning starts "
                    "when the replay memory is full): this run does no gradient update. For a short run pass "
                    "e.g. -params learning_starts:1000"
                )

        def _preprocess_action_noise(
            self, hyperparams: dict[str, Any], saved_hyperparams: dict[str, Any], env: Any
        ) -> dict[str, Any]:
            # None means "not set" for our keys (what converters of trials without them return)
            units = hyperparams.pop("noise_std_units", None) or "scaled"
            decay = hyperparams.pop("noise_decay", None)
            min_std = hyperparams.pop("noise_min_std", None)
            if hyperparams.get("noise_type") is None:
                # RL-Zoo leaves noise_std behind when noise_type is None (an Optuna trial without noise):
                # it would reach the constructor. No noise means no noise keys.
                hyperparams.pop("noise_type", None)
                hyperparams.pop("noise_std", None)
                return super()._preprocess_action_noise(hyperparams, saved_hyperparams, env)
            noise_type = hyperparams["noise_type"]
            if units not in NOISE_UNITS:
                raise ValueError(f"noise_std_units must be one of {NOISE_UNITS}, got {units!r}")
            noise_type = noise_type.strip()
            if noise_type == "decaying-normal":
                self._add_decaying_noise(hyperparams, env, units, decay, min_std)
                return super()._preprocess_action_noise(hyperparams, saved_hyperparams, env)
            if decay is not None or min_std is not None:
                raise ValueError(f"noise_decay and noise_min_std need noise_type: decaying-normal, got {noise_type!r}")
            if units == "action":
                hyperparams["noise_std"] = np.asarray(hyperparams["noise_std"], dtype=np.float64) / _half_range(
                    env.action_space
                )
            return super()._preprocess_action_noise(hyperparams, saved_hyperparams, env)

        def _add_decaying_noise(
            self, hyperparams: dict[str, Any], env: Any, units: str, decay: float | None, min_std: float | None
        ) -> None:
            del hyperparams["noise_type"]
            std = hyperparams.pop("noise_std")
            noise = decaying_noise(std, env.action_space, units, decay, min_std)
            hyperparams["action_noise"] = noise
            print(f"Applying {noise!r} (std {std} in {units} units)")
            callbacks = (
                self.specified_callbacks if isinstance(self.specified_callbacks, list) else [self.specified_callbacks]
            )
            if self.algo not in _SELF_DECAYING and not any("NoiseDecayCallback" in str(c) for c in callbacks):
                _warn(
                    f"{self.algo} does not decay a decaying-normal noise by itself: add "
                    "'callback: sb3_ad3.NoiseDecayCallback' to its hyperparameters"
                )

        def objective(self, trial: Any) -> float:
            # Which worker ran the trial (several machines may share one RDB storage)
            trial.set_user_attr("worker", f"{socket.gethostname()}:{os.getpid()}")
            self._study = trial.study
            return super().objective(trial)

        def hyperparameters_optimization(self) -> None:
            super().hyperparameters_optimization()
            study = self._study
            if study is None:
                return
            try:
                best = study.best_trial
            except ValueError:
                return
            print(f"Best trial number: {best.number} (value {best.value})")
            if self.storage is not None:
                study_name = study.study_name
                print(
                    f"Train with it: sb3-ad3-zoo train --algo {self.algo} --env {self.env_name.gym_id} "
                    f"--storage {self.storage} --study-name {study_name} --trial-id {best.number}"
                )

    class VirtualAgentsTrialEvalCallback(TrialEvalCallback):
        """RL-Zoo's trial evaluation, with its frequency counted in iterations for UAD3/UDDPG.

        ``-optimize`` sets ``eval_freq = n_timesteps / n_evaluations`` assuming one callback call per
        timestep; UAD3 and UDDPG call callbacks once per iteration of ``n_samples`` timesteps.
        """

        def _init_callback(self) -> None:
            super()._init_callback()
            if isinstance(self.model, VirtualAgentsMixin):
                self.eval_freq = max(self.eval_freq // self.model.n_samples, 1)

    _CLASSES.update(ZooExperimentManager=ZooExperimentManager, TrialEvalCallback=VirtualAgentsTrialEvalCallback)
    return _CLASSES


def register() -> None:
    """Make ad3, uad3 and uddpg RL-Zoo algorithms: ``ALGOS``, ``HYPERPARAMS_SAMPLER``,
    ``HYPERPARAMS_CONVERTER``; and let RL-Zoo's ``train`` use our experiment manager. Idempotent."""
    import rl_zoo3.exp_manager
    import rl_zoo3.train
    from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
    from rl_zoo3.utils import ALGOS

    # One dict each, shared by every RL-Zoo module that imported it
    ALGOS.update(PAPER_ALGOS)
    HYPERPARAMS_SAMPLER.update(SAMPLERS)
    HYPERPARAMS_CONVERTER.update(CONVERTERS)
    for algo in BASELINE_ALGOS:
        HYPERPARAMS_SAMPLER[algo] = _trial_without_noise_has_no_noise(HYPERPARAMS_SAMPLER[algo])
        HYPERPARAMS_CONVERTER[algo] = _trial_noise_replaces_yaml_noise(HYPERPARAMS_CONVERTER[algo])
    classes = _zoo_classes()
    rl_zoo3.train.ExperimentManager = classes["ZooExperimentManager"]  # type: ignore[misc]
    rl_zoo3.exp_manager.TrialEvalCallback = classes["TrialEvalCallback"]  # type: ignore[misc]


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
        return hyperparams

    sampler._sb3_ad3 = True  # type: ignore[attr-defined]
    sampler.__wrapped__ = sample  # type: ignore[attr-defined]
    return sampler


class _InferenceLoader:
    """Stands in for an algorithm class in ``ALGOS`` while ``enjoy``/``record_video`` run: ``load``
    with a replay buffer of one transition (RL-Zoo does this only for the algorithms it lists)."""

    def __init__(self, algo_class: type) -> None:
        self.algo_class = algo_class

    def load(self, path: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("buffer_size", 1)
        kwargs.setdefault("optimize_memory_usage", False)
        return self.algo_class.load(path, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.algo_class, name)


def _uses_replay_buffer(algo_class: type) -> bool:
    return "buffer_size" in inspect.signature(algo_class.__init__).parameters


@contextlib.contextmanager
def inference_loading() -> Iterator[None]:
    """Within this block, ``ALGOS[name].load`` of our replay-buffer algorithms passes ``buffer_size=1``."""
    from rl_zoo3.utils import ALGOS

    swapped = {name: cls for name, cls in PAPER_ALGOS.items() if _uses_replay_buffer(cls)}
    for name, cls in swapped.items():
        ALGOS[name] = _InferenceLoader(cls)  # type: ignore[assignment]
    try:
        yield
    finally:
        ALGOS.update(swapped)


def _peek(argv: Sequence[str]) -> argparse.Namespace:
    """The few options our defaults depend on, spelled in full (RL-Zoo parses everything itself)."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("-conf", "--conf-file", default=None)
    parser.add_argument("-optimize", "--optimize-hyperparameters", action="store_true")
    parser.add_argument("-f", "--folder", "--log-folder", dest="folder", default=None)
    return parser.parse_known_args(list(argv))[0]


def train_argv(argv: Sequence[str]) -> list[str]:
    """``train``'s arguments with the paper's evaluation protocol as defaults on its tasks: prepended,
    so that the user's own ``--eval-freq`` / ``--eval-episodes`` (later on the line) win."""
    peek = _peek(argv)
    defaults: list[str] = []
    if uses_paper_protocol(peek.algo, peek.env, peek.conf_file) and not peek.optimize_hyperparameters:
        defaults = ["--eval-freq", str(PAPER_EVAL_FREQ), "--eval-episodes", str(PAPER_EVAL_EPISODES)]
    return [*defaults, *argv]


def enjoy_argv(argv: Sequence[str]) -> list[str]:
    """``enjoy``/``record_video`` read models from ``logs`` (where ``train`` writes) unless told otherwise
    (RL-Zoo's default, ``rl-trained-agents``, is its Hugging Face download folder)."""
    return list(argv) if _peek(argv).folder is not None else ["--folder", "logs", *argv]


def _run(prog: str, argv: list[str], target: Any) -> None:
    saved = sys.argv
    sys.argv = [prog, *argv]
    try:
        target()
    finally:
        sys.argv = saved


def main(argv: Sequence[str] | None = None) -> None:
    """``sb3-ad3-zoo COMMAND [RL-Zoo options]`` (``python -m sb3_ad3.zoo`` is the same)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        print(f"Commands: {', '.join(_COMMANDS)}; each takes RL-Zoo's options (COMMAND --help).")
        return
    command, rest = argv[0], argv[1:]
    if command not in _COMMANDS:
        raise SystemExit(f"unknown command {command!r}; use one of {', '.join(_COMMANDS)}")
    register()
    prog = f"sb3-ad3-zoo {command}"
    if command == "train":
        from rl_zoo3.train import train

        _run(prog, train_argv(rest), train)
    elif command == "enjoy":
        from rl_zoo3.enjoy import enjoy

        with inference_loading():
            _run(prog, enjoy_argv(rest), enjoy)
    elif command == "record_video":
        with inference_loading():
            _run(prog, enjoy_argv(rest), lambda: runpy.run_module("rl_zoo3.record_video", run_name="__main__"))
    else:
        _disable_broken_rliable()
        from rl_zoo3 import plots

        _run(prog, rest, getattr(plots, command))


def _disable_broken_rliable() -> None:
    """RL-Zoo's plots use rliable when it imports; an installed but broken rliable (e.g. its ``arch``
    dependency against a newer pandas raises TypeError on import) would stop every plotting command."""
    try:
        import rliable.library  # noqa: F401
    except ImportError:
        return
    except Exception as error:  # a broken install, not a missing one
        _warn(f"rliable fails to import ({type(error).__name__}: {error}); plotting without rliable's plots")
        for name in ("rliable", "rliable.library", "rliable.metrics", "rliable.plot_utils"):
            sys.modules[name] = None  # type: ignore[assignment]  (imports of it now raise ImportError)


if __name__ == "__main__":
    main()
