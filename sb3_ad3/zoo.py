"""RL-Zoo front end: AD3, UAD3, UDDPG and UTD3 as RL-Zoo algorithms, with the paper's Table 1 as YAML.

    sb3-ad3-zoo train --algo ad3 --env Pendulum-v1 -n 6000 -params learning_starts:1000 --eval-episodes 10
                                                                   # a short run: about a minute
    sb3-ad3-zoo train --algo uad3 --env AD3/Maze1-v1 -n 400000     # 2,000 iterations of 200 agents
    sb3-ad3-zoo train --algo ad3 --env Pendulum-v1                 # Table 1's full budget: many hours
    sb3-ad3-zoo train --algo td3 --env AD3/RobotArm3-v0            # the baseline, also from Table 1
    sb3-ad3-zoo train --algo ad3 --env Pendulum-v1 -n 20000 -params learning_starts:1000 -optimize --n-trials 20
    sb3-ad3-zoo enjoy --algo ad3 --env Pendulum-v1 --no-render
    sb3-ad3-zoo record_video --algo ad3 --env Pendulum-v1 -n 200
    sb3-ad3-zoo plot_from_file | plot_train | all_plots ...          # RL-Zoo's plotting scripts
    python -m sb3_ad3.zoo ...                                       # the same

Every command is RL-Zoo's own (``rl_zoo3.train``, ``rl_zoo3.enjoy``, ...), with every option it
has; this module registers our algorithms, samplers and hyperparameter files, and changes these defaults:

- One torch thread (``--num-threads 1``; on these small networks several times faster than torch's
  default): ``--num-threads N`` sets N, ``--num-threads -1`` keeps torch's default.
- Before training, ``train`` prints the run's size (timesteps, updates, evaluations and episodes, episode
  lengths) and an estimate of its duration on this machine from a timed probe of a few seconds.
- ``train`` refuses a run that would do no gradient update (``-n`` at most ``learning_starts``, or less than
  one iteration of the virtual agents); ``--allow-no-updates`` runs it anyway.
- Default hyperparameters: ``hyperparams/<algo>.yml`` of this package (installed as
  ``sb3_ad3/hyperparams/``) for ad3, uad3, uddpg, utd3, and for td3/ddpg when the env is one of the
  paper's tasks (else RL-Zoo's own files). An explicit ``--conf-file`` wins; ``--conf-file paper`` and
  ``--conf-file zoo`` pick ours or RL-Zoo's.
- The paper's evaluation protocol as default on its tasks: ``--eval-freq 500 --eval-episodes 100``
  and evaluation episodes of at most Table 1's Runout steps (``max_episode_steps`` of the eval env);
  ``enjoy`` and ``record_video`` run episodes of at most Runout steps too (``--env-kwargs
  max_episode_steps:N`` sets your own).
- Exploration noise ``noise_type: decaying-normal`` (:class:`sb3_ad3.DecayingNormalActionNoise`)
  with ``noise_std``, ``noise_std_units`` (``scaled`` as RL-Zoo, or ``action``), ``noise_decay``,
  ``noise_min_std``; ``noise_std_units: action`` works for RL-Zoo's ``normal`` and
  ``ornstein-uhlenbeck`` too.
- Fixes on our side for RL-Zoo rough edges: models of our replay-buffer algorithms are loaded
  with ``buffer_size=1`` by ``enjoy``/``record_video``; an Optuna trial with ``noise_type: None``
  reloads; ``--trial-id 0`` loads trial 0 (RL-Zoo skips a falsy id); ``-optimize`` evaluates
  UAD3/UDDPG/UTD3 ``--n-evaluations`` times (their callbacks run once per iteration, not per timestep).

See docs/zoo.md.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import inspect
import io
import os
import random
import runpy
import socket
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces

import sb3_ad3.hyperparams
from sb3_ad3 import AD3, UAD3, UDDPG, UTD3, DecayingNormalActionNoise
from sb3_ad3.common.virtual_agents import VirtualAgentsMixin
from sb3_ad3.envs import EVAL_MAX_EPISODE_STEPS
from sb3_ad3.zoo_samplers import CONVERTERS, SAMPLERS, print_line, trial_noise_line

#: our algorithms, under the names RL-Zoo's ``--algo`` takes
PAPER_ALGOS: dict[str, type] = {"ad3": AD3, "uad3": UAD3, "uddpg": UDDPG, "utd3": UTD3}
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


class NoUpdatesError(ValueError):
    """A ``train`` run that would end without a single gradient update."""


def _number(value: Any) -> str:
    """A std as the user wrote it: one number, or one per action dimension."""
    array = np.asarray(value, dtype=np.float64)
    if array.size == 1:
        return f"{float(array.reshape(-1)[0]):g}"
    return "[" + ", ".join(f"{float(v):g}" for v in array.reshape(-1)) + "]"


def _bounds(action_space: spaces.Space) -> str:
    if not isinstance(action_space, spaces.Box):
        return str(action_space)
    low, high = np.unique(action_space.low), np.unique(action_space.high)
    if low.size == 1 and high.size == 1:
        return f"actions in [{low[0]:g}, {high[0]:g}]"
    return f"actions in [{_number(action_space.low)}, {_number(action_space.high)}]"


_DEFAULT_DECAY = inspect.signature(DecayingNormalActionNoise).parameters["decay"].default


def describe_noise(
    noise_type: str, std: Any, units: str, action_space: spaces.Space, decay: Any = None, min_std: Any = None
) -> str:
    """The exploration noise in one line: its std as one number in one unit (the unit it was given in)."""
    unit = "action units" if units == "action" else "scaled units (a fraction of the half-range)"
    text = f"{noise_type}, std {_number(std)} in {unit}, {_bounds(action_space)}"
    if noise_type == "decaying-normal":
        text += f"; std x {_DEFAULT_DECAY if decay is None else decay:g} per update"
        if min_std is not None:
            text += f", floor {_number(min_std)}"
    return text


def _format_duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


@dataclasses.dataclass(frozen=True)
class RunSize:
    """What one ``train`` run (or one Optuna trial) does, counted before it starts."""

    timesteps: int
    #: env steps before learning starts (replay-buffer algorithms), without an update
    warmup_steps: int
    #: env steps (replay-buffer algorithms) or iterations (virtual agents) that end with an update
    update_steps: int
    updates: int
    evaluations: int
    eval_episodes: int
    #: the eval env's episode limit; an episode may end sooner
    eval_episode_steps: int | None
    train_episode_steps: int | None
    #: virtual agents per iteration (UAD3, UDDPG, UTD3), else None
    n_samples: int | None = None

    @property
    def max_eval_steps(self) -> int:
        return self.evaluations * self.eval_episodes * (self.eval_episode_steps or 0)

    def describe(self) -> str:
        if self.n_samples is not None:
            training = (
                f"{self.timesteps:,} timesteps = {self.updates:,} iterations of {self.n_samples} virtual agents, "
                "one update each (no training episodes)"
            )
        else:
            limit = self.train_episode_steps
            episodes = f"; training episodes of at most {limit} steps" if limit else ""
            training = (
                f"{self.timesteps:,} timesteps = {self.warmup_steps:,} steps filling the replay memory "
                f"(learning_starts) + {self.update_steps:,} steps with {self.updates:,} updates{episodes}"
            )
        if self.evaluations == 0:
            return f"{training}; no evaluation"
        length = f"at most {self.eval_episode_steps} steps" if self.eval_episode_steps else "no step limit"
        return (
            f"{training}; {self.evaluations:,} evaluation{'s' if self.evaluations != 1 else ''} x "
            f"{self.eval_episodes} episodes of {length} "
            f"(up to {self.max_eval_steps:,} evaluation steps)"
        )


def run_size(
    model: Any,
    n_timesteps: int,
    eval_freq: int,
    eval_episodes: int,
    eval_episode_steps: int | None,
    train_episode_steps: int | None = None,
) -> RunSize:
    """The size of ``model.learn(n_timesteps)`` with an evaluation every ``eval_freq`` callback calls
    (what SB3's ``EvalCallback`` counts: env steps per env, or iterations of the virtual agents)."""
    if isinstance(model, VirtualAgentsMixin):
        iterations = -(-n_timesteps // model.n_samples)  # learn() runs whole iterations
        calls, warmup, update_steps, updates = iterations, 0, iterations, iterations
        n_samples: int | None = model.n_samples
    else:
        n_envs = max(int(model.n_envs), 1)
        calls = -(-n_timesteps // n_envs)
        warmup = min(n_timesteps, int(model.learning_starts))
        update_steps = n_timesteps - warmup
        frequency = max(int(model.train_freq.frequency), 1)
        gradient_steps = int(model.gradient_steps)
        rollouts = update_steps // (frequency * n_envs)  # ("episode" units: counted as steps, an estimate)
        updates = rollouts * (gradient_steps if gradient_steps > 0 else frequency * n_envs)
        n_samples = None
    evaluations = calls // eval_freq if eval_freq > 0 else 0
    return RunSize(
        n_timesteps, warmup, update_steps, updates, evaluations, eval_episodes, eval_episode_steps,
        train_episode_steps, n_samples,
    )


@dataclasses.dataclass(frozen=True)
class Rates:
    """Seconds per warm-up step, per step (or iteration) with its update, and per evaluation step."""

    warmup_step: float
    update_step: float
    eval_step: float

    def estimate(self, size: RunSize) -> tuple[float, float]:
        """(training seconds, evaluation seconds at most)."""
        training = size.warmup_steps * self.warmup_step + size.update_steps * self.update_step
        return training, size.max_eval_steps * self.eval_step

    def describe(self, size: RunSize) -> str:
        training, evaluation = self.estimate(size)
        per = "iteration" if size.n_samples is not None else "step with an update"
        text = f"about {_format_duration(training + evaluation)}: training {_format_duration(training)}"
        if size.evaluations:
            text += f", evaluation at most {_format_duration(evaluation)}"
        return f"{text} ({1000 * self.update_step:.2f} ms per {per}, {1e6 * self.eval_step:.0f} us per evaluation step)"


@contextlib.contextmanager
def _preserved_random_state() -> Iterator[None]:
    """Leaves Python's, NumPy's and torch's global generators as they were: a probe does not change the run."""
    states = (random.getstate(), np.random.get_state(), th.get_rng_state())
    cuda = th.cuda.get_rng_state_all() if th.cuda.is_available() else None
    try:
        yield
    finally:
        random.setstate(states[0])
        np.random.set_state(states[1])
        th.set_rng_state(states[2])
        if cuda is not None:
            th.cuda.set_rng_state_all(cuda)


def probe_rates(model: Any, env: Any, eval_env: Any, seconds: float = 2.0) -> Rates:
    """Time a copy of ``model`` (saved and loaded, on ``env``): some steps filling its replay memory, steps
    (or iterations) with updates for about ``seconds``, and one evaluation episode on ``eval_env``.
    The model, its env and the global random generators are left as they were."""
    from stable_baselines3.common.evaluation import evaluate_policy

    with _preserved_random_state():
        buffer = io.BytesIO()
        model.save(buffer, exclude=["learn"])  # (a wrapper of learn set on the model is no state of it)
        buffer.seek(0)
        virtual = isinstance(model, VirtualAgentsMixin)
        warmup = 0 if virtual else max(int(model.batch_size), 100)
        overrides: dict[str, Any] = {} if virtual else {"buffer_size": warmup + 2000, "learning_starts": warmup}
        probe = type(model).load(buffer, env=env, device=model.device, verbose=0, tensorboard_log=None, **overrides)
        chunk = probe.n_samples * 5 if virtual else 50
        start = time.perf_counter()
        probe.learn(warmup if warmup else chunk, log_interval=None)  # setup costs included here
        warmup_step = (time.perf_counter() - start) / warmup if warmup else 0.0
        counted, start = 0, time.perf_counter()
        while counted < 2 * chunk or (time.perf_counter() - start < seconds and counted < 100 * chunk):
            probe.learn(chunk, reset_num_timesteps=False, log_interval=None)
            counted += chunk
        update_step = (time.perf_counter() - start) / (counted // probe.n_samples if virtual else counted)
        start = time.perf_counter()
        _, lengths = evaluate_policy(probe, eval_env, n_eval_episodes=1, return_episode_rewards=True)
        eval_step = (time.perf_counter() - start) / max(int(sum(lengths)), 1)
    return Rates(warmup_step, update_step, eval_step)


def _episode_limit(vec_env: Any) -> int | None:
    spec = vec_env.get_attr("spec")[0]
    return getattr(spec, "max_episode_steps", None)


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
    from rl_zoo3.utils import ALGOS, SimpleLinearSchedule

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
            self._refuse_if_no_updates(result[0])
            return result

        #: ``--allow-no-updates``: train (and save) a model that never had a gradient update
        allow_no_updates = False
        #: print an estimate of the duration, from a timed probe, before a run that is not short
        estimate_duration = True
        #: seconds the probe spends on updates
        probe_seconds = 2.0
        #: a run of at most this many updates and 50 times as many evaluation steps is not probed
        short_run_updates = 1000

        def _refuse_if_no_updates(self, hyperparams: dict[str, Any]) -> None:
            learning_starts = hyperparams.get("learning_starts")
            problem = None
            if self.algo in PAPER_ALGOS and "n_samples" in inspect.signature(PAPER_ALGOS[self.algo]).parameters:
                n_samples = hyperparams.get("n_samples", 200)
                if self.n_timesteps < n_samples:
                    problem = (
                        f"-n {self.n_timesteps} is less than one iteration of {self.algo} (n_samples={n_samples} "
                        f"transitions per update): pass -n {n_samples} or more, or a smaller -params n_samples:N"
                    )
            elif isinstance(learning_starts, int) and self.n_timesteps <= learning_starts:
                problem = (
                    f"-n {self.n_timesteps} is at most learning_starts={learning_starts} (Table 1: learning starts "
                    "when the replay memory is full), so this run would do no gradient update. Shorten the warm-up "
                    f"for a short run, e.g. -params learning_starts:{min(1000, max(self.n_timesteps // 10, 1))}, "
                    "or pass a larger -n"
                )
            if problem is None:
                return
            if not self.allow_no_updates:
                raise NoUpdatesError(f"{problem}. (--allow-no-updates runs it anyway.)")
            _warn(f"{problem}; running anyway (--allow-no-updates)")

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
            self._print_noise(describe_noise(noise_type, hyperparams["noise_std"], units, env.action_space))
            if units == "action":
                hyperparams["noise_std"] = np.asarray(hyperparams["noise_std"], dtype=np.float64) / _half_range(
                    env.action_space
                )
            with contextlib.redirect_stdout(io.StringIO()):  # RL-Zoo prints the std in scaled units: ours above
                return super()._preprocess_action_noise(hyperparams, saved_hyperparams, env)

        def _print_noise(self, description: str) -> None:
            if self.optimize_hyperparameters:
                print(f"Exploration noise of the file: {description} (each trial samples its own, printed with it)")
            else:
                print(f"Exploration noise: {description}")

        def _add_decaying_noise(
            self, hyperparams: dict[str, Any], env: Any, units: str, decay: float | None, min_std: float | None
        ) -> None:
            del hyperparams["noise_type"]
            std = hyperparams.pop("noise_std")
            noise = decaying_noise(std, env.action_space, units, decay, min_std)
            hyperparams["action_noise"] = noise
            self._print_noise(describe_noise("decaying-normal", std, units, env.action_space, decay, min_std))
            callbacks = (
                self.specified_callbacks if isinstance(self.specified_callbacks, list) else [self.specified_callbacks]
            )
            if self.algo not in _SELF_DECAYING and not any("NoiseDecayCallback" in str(c) for c in callbacks):
                _warn(
                    f"{self.algo} does not decay a decaying-normal noise by itself: add "
                    "'callback: sb3_ad3.NoiseDecayCallback' to its hyperparameters"
                )

        def learn(self, model: Any) -> None:
            self.announce_run(model)
            super().learn(model)

        def announce_run(self, model: Any) -> RunSize | None:
            """Print the run's size, the torch threads, and (unless the run is short) its estimated duration
            (off-policy algorithms: ours, td3, ddpg, sac, ...)."""
            from stable_baselines3.common.callbacks import EvalCallback
            from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

            if not isinstance(model, OffPolicyAlgorithm):
                return None
            evaluation = next((c for c in self.callbacks if isinstance(c, EvalCallback)), None)
            eval_limit = _episode_limit(evaluation.eval_env) if evaluation is not None else None
            size = run_size(
                model,
                self.n_timesteps,
                evaluation.eval_freq if evaluation is not None else 0,
                evaluation.n_eval_episodes if evaluation is not None else 0,
                eval_limit,
                None if isinstance(model, VirtualAgentsMixin) else _episode_limit(model.env),
            )
            print(f"Run size: {size.describe()}")
            self._print_estimate(model, size, lambda rates: f"Estimated duration: {rates.describe(size)}")
            return size

        def _print_estimate(self, model: Any, size: RunSize, line: Any) -> Rates | None:
            threads = f"{th.get_num_threads()} torch thread(s)"
            if size.updates <= self.short_run_updates and size.max_eval_steps <= 50 * self.short_run_updates:
                print(f"A short run ({threads}): no duration probe")
                return None
            if not self.estimate_duration:
                return None
            with _preserved_random_state():
                env, eval_env = self.create_envs(1, no_log=True), self.create_envs(1, eval_env=True)
                try:
                    rates = probe_rates(model, env, eval_env, self.probe_seconds)
                except Exception as error:  # an estimate must not stop the run
                    _warn(f"no duration estimate, the probe failed ({type(error).__name__}: {error})")
                    return None
                finally:
                    env.close()
                    eval_env.close()
            print(f"{line(rates)}, on this machine with {threads}, from a timed probe", flush=True)
            return rates

        def announce_study(self) -> None:
            """Before ``-optimize``: each trial's size and, from a probe of the file's settings, its duration."""
            from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

            if not issubclass(ALGOS[self.algo], OffPolicyAlgorithm):
                return
            env = self.create_envs(1, no_log=True)
            eval_env = self.create_envs(1, eval_env=True)
            with _preserved_random_state():
                model = ALGOS[self.algo](env=env, seed=self.seed, verbose=0, device=self.device, **self._hyperparams)
            n_evaluations = self.n_evaluations or 1
            size = run_size(
                model, self.n_timesteps, max(self.n_timesteps // n_evaluations, 1), self.n_eval_episodes,
                _episode_limit(eval_env), None if isinstance(model, VirtualAgentsMixin) else _episode_limit(env),
            )
            if isinstance(model, VirtualAgentsMixin):  # TrialEvalCallback counts iterations for them (below)
                size = dataclasses.replace(size, evaluations=n_evaluations)
            eval_env.close()
            trials = f"{self.n_trials} trials" + (f", {self.n_jobs} at a time" if self.n_jobs > 1 else "")
            print(f"Study: {trials}; each trial (the file's settings, trials sample their own): {size.describe()}")

            def line(rates: Rates) -> str:
                per_trial = sum(rates.estimate(size))
                return (
                    f"Estimated duration: {rates.describe(size)} per trial; {self.n_trials} trials about "
                    f"{_format_duration(per_trial * self.n_trials)} one at a time"
                )

            self._print_estimate(model, size, line)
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
            noise_type = trial.params["noise_type"]
            description = (
                "none" if noise_type is None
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
    parser.add_argument("--env-kwargs", nargs="+", default=None)
    return parser.parse_known_args(list(argv))[0]


#: the front end's own flag of ``train`` (not passed to RL-Zoo)
ALLOW_NO_UPDATES = "--allow-no-updates"
#: torch threads unless ``--num-threads`` says otherwise
DEFAULT_NUM_THREADS = 1


def train_argv(argv: Sequence[str]) -> list[str]:
    """``train``'s arguments with our defaults prepended, so that the user's own options (later on the
    line) win: one torch thread, and the paper's evaluation protocol on its tasks."""
    peek = _peek(argv)
    defaults = ["--num-threads", str(DEFAULT_NUM_THREADS)]
    if uses_paper_protocol(peek.algo, peek.env, peek.conf_file) and not peek.optimize_hyperparameters:
        defaults += ["--eval-freq", str(PAPER_EVAL_FREQ), "--eval-episodes", str(PAPER_EVAL_EPISODES)]
    return [*defaults, *argv]


def enjoy_argv(argv: Sequence[str], threads: bool = True) -> list[str]:
    """``enjoy``/``record_video``: models from ``logs`` (where ``train`` writes; RL-Zoo's default,
    ``rl-trained-agents``, is its Hugging Face download folder), one torch thread (``threads``: enjoy
    has the option, record_video not), and on the paper's tasks episodes of at most Runout steps, the
    paper's evaluation length, unless ``--env-kwargs max_episode_steps:N`` says otherwise."""
    argv = list(argv)
    peek = _peek(argv)
    if peek.folder is None:
        argv = ["--folder", "logs", *argv]
    if threads:
        argv = ["--num-threads", str(DEFAULT_NUM_THREADS), *argv]
    user_sets_limit = any(item.startswith("max_episode_steps:") for item in peek.env_kwargs or [])
    if peek.env in EVAL_MAX_EPISODE_STEPS and not user_sets_limit:
        limit = f"max_episode_steps:{EVAL_MAX_EPISODE_STEPS[peek.env]}"
        if peek.env_kwargs is None:
            argv += ["--env-kwargs", limit]
        else:  # into the user's own --env-kwargs (a second one would replace it)
            position = len(argv) - 1 - argv[::-1].index("--env-kwargs")
            argv.insert(position + 1, limit)
    return argv


def describe_episodes(argv: Sequence[str]) -> str:
    """How long the episodes of ``enjoy``/``record_video`` with these (final) arguments are."""
    peek = _peek(argv)
    limits = [item.split(":", 1)[1] for item in peek.env_kwargs or [] if item.startswith("max_episode_steps:")]
    if limits and peek.env in EVAL_MAX_EPISODE_STEPS and limits[-1] == str(EVAL_MAX_EPISODE_STEPS[peek.env]):
        return (
            f"Episodes of at most {limits[-1]} steps (Table 1's Runout, the paper's evaluation length; "
            "--env-kwargs max_episode_steps:N to change)"
        )
    if limits:
        return f"Episodes of at most {limits[-1]} steps (--env-kwargs)"
    return "Episodes as long as the run's training env allows (its env_kwargs, else the env's own limit)"


def _run(prog: str, argv: list[str], target: Any, help_epilog: str | None = None) -> None:
    saved = sys.argv
    sys.argv = [prog, *argv]
    try:
        target()
    except SystemExit:
        if help_epilog is not None and ("-h" in argv or "--help" in argv):
            print(help_epilog)
        raise
    finally:
        sys.argv = saved


_TRAIN_HELP = f"""
sb3-ad3-zoo train, on top of RL-Zoo's options above:
  --num-threads N       torch threads; default here {DEFAULT_NUM_THREADS} (much faster on these small networks);
                        -1 keeps torch's default
  {ALLOW_NO_UPDATES}    run even if -n is at most learning_starts (the model would never be updated)
  --checkpoint-every N  checkpoint the run every N updates into <run folder>/checkpoints/
  --resume-checkpoint PATH  continue the run of a checkpoint (file or folder) exactly (docs/checkpoints.md)
  defaults on the paper's tasks: --eval-freq {PAPER_EVAL_FREQ} --eval-episodes {PAPER_EVAL_EPISODES}, eval episodes
  of at most Runout steps; before training it prints the run's size and an estimated duration (docs/zoo.md)"""
_ENJOY_HELP = f"""
sb3-ad3-zoo enjoy / record_video, on top of RL-Zoo's options above: --folder logs, {DEFAULT_NUM_THREADS} torch thread
  (enjoy: --num-threads N), episodes of at most Runout steps on the paper's tasks (--env-kwargs max_episode_steps:N)"""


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

        rest, checkpointing = checkpoint_options(rest)
        manager = _zoo_classes()["ZooExperimentManager"]
        manager.allow_no_updates = ALLOW_NO_UPDATES in rest
        try:
            with checkpointed_experiments(*checkpointing):
                _run(prog, train_argv([arg for arg in rest if arg != ALLOW_NO_UPDATES]), train, _TRAIN_HELP)
        except NoUpdatesError as error:
            raise SystemExit(f"{prog}: error: {error}") from None
        finally:
            manager.allow_no_updates = False
    elif command == "enjoy":
        from rl_zoo3.enjoy import enjoy

        args = enjoy_argv(rest)
        print(describe_episodes(args))
        with inference_loading():
            _run(prog, args, enjoy, _ENJOY_HELP)
    elif command == "record_video":
        args = enjoy_argv(rest, threads=False)
        print(describe_episodes(args))
        threads = th.get_num_threads()
        th.set_num_threads(DEFAULT_NUM_THREADS)
        try:
            with inference_loading():
                _run(prog, args, lambda: runpy.run_module("rl_zoo3.record_video", run_name="__main__"), _ENJOY_HELP)
        finally:
            th.set_num_threads(threads)
    else:
        _disable_broken_rliable()
        from rl_zoo3 import plots

        _run(prog, rest, getattr(plots, command))


CHECKPOINT_EVERY = "--checkpoint-every"
RESUME_CHECKPOINT = "--resume-checkpoint"


def checkpoint_options(argv: Sequence[str]) -> tuple[list[str], tuple[int, str | None]]:
    """Take ``--checkpoint-every N`` (updates) and ``--resume-checkpoint PATH`` out of ``train``'s arguments."""
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument(CHECKPOINT_EVERY, type=int, default=0, dest="every")
    parser.add_argument(RESUME_CHECKPOINT, default=None, dest="resume")
    options, rest = parser.parse_known_args(list(argv))
    if options.every < 0:
        raise SystemExit(f"sb3-ad3-zoo train: error: {CHECKPOINT_EVERY} must be >= 0, got {options.every}")
    return rest, (options.every, options.resume)


@contextlib.contextmanager
def checkpointed_experiments(every: int = 0, resume: str | None = None) -> Iterator[None]:
    """While it is open, RL-Zoo's ``train`` checkpoints its run every ``every`` updates into
    ``<run folder>/checkpoints/`` (:mod:`sb3_ad3.common.checkpoint`), and, given ``resume`` (a checkpoint
    file or folder), continues that run exactly, to its total, instead of starting a new model: the
    model, replay buffer, env and random states are the checkpoint's, the callbacks' states too (RL-Zoo's
    EvalCallback: its evaluations and best reward). Pass the options the run was started with."""
    if not every and resume is None:
        yield
        return
    import rl_zoo3.train

    from sb3_ad3.common.checkpoint import TrainingCheckpointCallback, load_checkpoint

    base = rl_zoo3.train.ExperimentManager

    class CheckpointedExperimentManager(base):  # type: ignore[misc, valid-type]
        def setup_experiment(self) -> Any:
            results = super().setup_experiment()
            self._checkpoint = None
            if results is None or resume is None:
                return results
            fresh, saved_hyperparams = results
            fresh.get_env().close()
            model, self._checkpoint = load_checkpoint(resume, device=self.device)
            print(f"Continuing {self._checkpoint.path} at update {self._checkpoint.n_updates}: "
                  f"{self._checkpoint.remaining_timesteps} of {self._checkpoint.total_timesteps} timesteps to go")
            return model, saved_hyperparams

        def learn(self, model: Any) -> None:
            checkpoint = self._checkpoint
            track = {f"callback{k}": callback for k, callback in enumerate(self.callbacks)}
            self.callbacks.append(TrainingCheckpointCallback(
                Path(self.save_path) / "checkpoints", every or 2**62, track=track, resume_from=checkpoint
            ))
            if checkpoint is None:
                super().learn(model)
                return
            self.n_timesteps = checkpoint.remaining_timesteps
            # RL-Zoo's learn() calls model.learn(n_timesteps, ...): continue the run's counters and schedules
            model.learn = lambda *args, **kwargs: type(model).learn(model, *args, reset_num_timesteps=False, **kwargs)
            try:
                super().learn(model)
            finally:
                del model.learn  # not an attribute to save with the model

    rl_zoo3.train.ExperimentManager = CheckpointedExperimentManager  # type: ignore[misc]
    try:
        yield
    finally:
        rl_zoo3.train.ExperimentManager = base  # type: ignore[misc]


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
