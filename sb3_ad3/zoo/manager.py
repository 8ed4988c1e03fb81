"""RL-Zoo's ``ExperimentManager`` with our defaults, our YAML entries, the run's size, and checkpoints.

Importing this module imports RL-Zoo (the optional ``zoo`` extra); :func:`sb3_ad3.zoo.register` does.
"""

from __future__ import annotations

import contextlib
import difflib
import inspect
import shutil
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import torch as th
from gymnasium import spaces
from rl_zoo3.exp_manager import ExperimentManager
from rl_zoo3.utils import ALGOS, SimpleLinearSchedule
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_ad3.common.checkpoint import Checkpoint, load_checkpoint
from sb3_ad3.common.yaml_entry import NOISE_KEYS, RUN_KEYS, is_unbiased, model_kwargs
from sb3_ad3.envs import EVAL_MAX_EPISODE_STEPS
from sb3_ad3.zoo import sizing
from sb3_ad3.zoo.checkpointing import (
    NEVER,
    RUN_RECORD,
    RunInterrupted,
    RunRecord,
    ZooCheckpoints,
    check_resume,
    save_best_model_atomically,
    stop_at_next_iteration,
)
from sb3_ad3.zoo.config import (
    BASELINE_ALGOS,
    PAPER_ALGOS,
    NoUpdatesError,
    ZooError,
    describe_noise,
    resolve_config,
    uses_paper_protocol,
    warn,
)
from sb3_ad3.zoo.tuning import StudyMixin

# Algorithms that decay a DecayingNormalActionNoise themselves; others need sb3_ad3.NoiseDecayCallback
_SELF_DECAYING = tuple(PAPER_ALGOS)
# Keys of an entry read by sb3_ad3.common.yaml_entry, not by RL-Zoo (which would eval a policy_kwargs string)
_ENTRY_KEYS = ("policy_kwargs", "callback")


class UnsupportedEnvError(ZooError):
    """An env whose action space the algorithm cannot act in."""


class UnknownHyperparameterError(ZooError):
    """A ``-params`` key that neither the algorithm nor RL-Zoo's entry takes (a typo, most often)."""


#: keys of an entry that RL-Zoo or sb3_ad3.common.yaml_entry read, not the algorithm's constructor
_ENTRY_ONLY_KEYS = frozenset((*RUN_KEYS, *NOISE_KEYS, *_ENTRY_KEYS))


def unknown_hyperparameters(algorithm: type, keys: Iterable[str]) -> str | None:
    """What is wrong with ``keys`` (``-params``) for ``algorithm``: each key it does not take, with the
    closest one it takes; None when every key is known (or the constructor takes any keyword)."""
    parameters = inspect.signature(algorithm).parameters
    if any(parameter.kind is inspect.Parameter.VAR_KEYWORD for parameter in parameters.values()):
        return None
    known = sorted({*parameters, *_ENTRY_ONLY_KEYS} - {"self", "env"})
    problems = []
    for key in keys:
        if key in known:
            continue
        close = difflib.get_close_matches(key, known, n=1)
        problems.append(f"{key!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    if not problems:
        return None
    shown = ", ".join(key for key in known if not key.startswith("_"))
    return f"-params: {algorithm.__name__} has no hyperparameter {', '.join(problems)}. It takes: {shown}"


class ZooExperimentManager(StudyMixin, ExperimentManager):
    """RL-Zoo's ``ExperimentManager`` with our defaults and preprocessing (see :mod:`sb3_ad3.zoo`)."""

    #: ``--allow-no-updates``: train (and save) a model that never had a gradient update
    allow_no_updates = False
    #: ``--checkpoint-every N`` (0: none) and ``--resume-checkpoint PATH`` (:meth:`front_end_options`)
    checkpoint_every = 0
    resume_checkpoint: str | None = None
    #: ``train``'s arguments as the user gave them (:meth:`front_end_options`; None: ``sys.argv``), for the
    #: command printed after ``-optimize``
    command_argv: list[str] | None = None
    #: print an estimate of the duration, from a timed probe, before a run that is not short
    estimate_duration = True
    #: seconds the probe spends on updates
    probe_seconds = 2.0
    #: a run of at most this many updates and 50 times as many evaluation steps is not probed
    short_run_updates = 1000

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
        self._entry: dict[str, Any] = {}
        self._checkpoint: Checkpoint | None = None
        self._made_folder = False  # whether setup_experiment made the run folder
        self._user_params: dict[str, Any] = dict(arguments["hyperparams"] or {})  # -params, as given
        super().__init__(*bound.args[1:], **bound.kwargs)
        self._frequencies = (self.eval_freq, self.save_freq)  # as given (create_callbacks divides them by n_envs)
        # RL-Zoo loads a trial only when ``trial_id`` is truthy: load trial 0 here, with the same
        # precedence (YAML < trial < -params).
        if self.trial_id == 0 and self.storage and self.study_name:
            print("Loading from Optuna study (trial 0)...")
            trial_params = self.load_trial(self.storage, self.study_name, 0)
            self.custom_hyperparams = {**trial_params, **(self.custom_hyperparams or {})}

    @classmethod
    @contextlib.contextmanager
    def front_end_options(
        cls,
        allow_no_updates: bool = False,
        checkpoint_every: int = 0,
        resume_checkpoint: str | None = None,
        command_argv: Sequence[str] | None = None,
    ) -> Iterator[None]:
        """The front end's own options of ``train``, and its arguments as typed (``command_argv``), for the
        runs made while the block is open."""
        saved = cls.allow_no_updates, cls.checkpoint_every, cls.resume_checkpoint, cls.command_argv
        cls.allow_no_updates, cls.checkpoint_every, cls.resume_checkpoint = (
            allow_no_updates,
            checkpoint_every,
            resume_checkpoint,
        )
        cls.command_argv = None if command_argv is None else list(command_argv)
        try:
            yield
        finally:
            cls.allow_no_updates, cls.checkpoint_every, cls.resume_checkpoint, cls.command_argv = saved

    # --- hyperparameters ------------------------------------------------------------------------------

    def read_hyperparameters(self) -> tuple[dict[str, Any], dict[str, Any]]:
        # A typo in -params first: the checks below (and the constructor's TypeError) would hide it
        unknown = unknown_hyperparameters(ALGOS[self.algo], self._user_params) if self.algo in ALGOS else None
        if unknown is not None:
            raise UnknownHyperparameterError(unknown)
        problem = self._unsupported_action_space()  # before RL-Zoo's "Hyperparameters not found" (or "default")
        if problem is not None:
            raise UnsupportedEnvError(problem)
        return super().read_hyperparameters()

    def _unsupported_action_space(self) -> str | None:
        """Why the env does not suit the algorithm, for ours and the baselines (continuous actions only)."""
        import gymnasium as gym

        if self.algo not in PAPER_ALGOS and self.algo not in BASELINE_ALGOS:
            return None
        try:
            env = gym.make(self.env_name.gym_id)
        except Exception:  # an env that cannot be made this way: RL-Zoo's message stands
            return None
        space = env.action_space
        env.close()
        if isinstance(space, spaces.Box):
            return None
        return f"{self.algo} needs a continuous (Box) action space; {self.env_name.gym_id} has {space}"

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
        self._entry = {key: hyperparams.pop(key) for key in _ENTRY_KEYS if key in hyperparams}
        result = super()._preprocess_hyperparams(hyperparams)
        self.specified_callbacks = self._entry.get("callback") or []  # RL-Zoo builds each trial's from it
        self._refuse_if_no_updates(result[0])
        return result

    def _refuse_if_no_updates(self, hyperparams: dict[str, Any]) -> None:
        learning_starts = hyperparams.get("learning_starts")
        problem = None
        if is_unbiased(ALGOS[self.algo]):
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
        warn(f"{problem}; running anyway (--allow-no-updates)")

    def _preprocess_action_noise(
        self, hyperparams: dict[str, Any], saved_hyperparams: dict[str, Any], env: Any
    ) -> dict[str, Any]:
        # None means "not set" for every noise key (what converters of trials without them return)
        noise = {key: hyperparams.pop(key, None) for key in NOISE_KEYS}
        kwargs, callbacks = model_kwargs({**hyperparams, **noise, **self._entry}, env.action_space)
        self.callbacks[:0] = callbacks  # where RL-Zoo puts the entry's callbacks: before its own
        if noise["noise_type"] is not None:
            noise_type = noise["noise_type"].strip()
            self._print_noise(
                describe_noise(
                    noise_type,
                    noise["noise_std"],
                    noise["noise_std_units"] or "scaled",
                    env.action_space,
                    noise["noise_decay"],
                    noise["noise_min_std"],
                )
            )
            decays = self.algo in _SELF_DECAYING or "NoiseDecayCallback" in str(self.specified_callbacks)
            if noise_type == "decaying-normal" and not decays:
                warn(
                    f"{self.algo} does not decay a decaying-normal noise by itself: add "
                    "'callback: sb3_ad3.NoiseDecayCallback' to its hyperparameters"
                )
        return super()._preprocess_action_noise(kwargs, saved_hyperparams, env)  # n_actions, for the samplers

    def _print_noise(self, description: str) -> None:
        if self.optimize_hyperparameters:
            print(f"Exploration noise of the file: {description} (each trial samples its own, printed with it)")
        else:
            print(f"Exploration noise: {description}")

    # --- the run ----------------------------------------------------------------------------------------

    def create_callbacks(self) -> None:
        super().create_callbacks()
        for callback in self.callbacks:
            if isinstance(callback, EvalCallback):
                save_best_model_atomically(callback)

    def setup_experiment(self) -> Any:
        """RL-Zoo's, then with ``--resume-checkpoint`` the checkpoint's model in place of the fresh one. A
        run that fails here (e.g. a ``policy_kwargs`` key the policy does not take) leaves no run folder
        behind (nor one that fails at the start of :meth:`learn`)."""
        folder = Path(self.save_path)
        existed = folder.exists()
        self._made_folder = False
        try:
            results = super().setup_experiment()
            if results is not None and self.resume_checkpoint is not None:
                fresh, saved_hyperparams = results
                fresh_env = fresh.get_env()
                if fresh_env is not None:
                    fresh_env.close()
                model, self._checkpoint = load_checkpoint(self.resume_checkpoint, device=self.device)
                check_resume(self._checkpoint, self.n_timesteps, self.callback_options(), list(self._tracked()))
                print(
                    f"Continuing {self._checkpoint.path} at update {self._checkpoint.n_updates}: "
                    f"{self._checkpoint.remaining_timesteps} of {self._checkpoint.total_timesteps} timesteps to go"
                )
                results = model, saved_hyperparams
        except BaseException:
            if not existed:
                self._made_folder = True
                self._remove_run_folder()
            raise
        self._made_folder = not existed and folder.exists()
        return results

    def _remove_run_folder(self) -> None:
        """After a failure before training: remove the run's folder (made by this run), so that ``enjoy``
        finds the previous run."""
        folder = Path(self.save_path)
        if self._made_folder and folder.exists():
            shutil.rmtree(folder, ignore_errors=True)
            warn(f"the run failed before training: its folder {folder} is removed")

    def callback_options(self) -> dict[str, Any]:
        """The options that decide the run's callbacks; a resumed run must have the checkpoint's."""
        eval_freq, save_freq = self._frequencies
        options: dict[str, Any] = {"--eval-freq": eval_freq if eval_freq > 0 else "none"}
        if eval_freq > 0:
            options.update({"--eval-episodes": self.n_eval_episodes, "--n-eval-envs": self.n_eval_envs})
        options["--save-freq"] = save_freq if save_freq > 0 else "none"
        options["--progress"] = "on" if self.show_progress else "off"
        options["callback"] = repr(self.specified_callbacks) if self.specified_callbacks else "none"
        return options

    def _tracked(self) -> dict[str, Any]:
        """What the run's checkpoints hold beside the model: its callbacks' states, and (from this version on)
        the :class:`RunRecord`."""
        track: dict[str, Any] = {f"callback{k}": callback for k, callback in enumerate(self.callbacks)}
        if self._checkpoint is None or RUN_RECORD in self._checkpoint.tracked:
            evaluates = any(isinstance(callback, EvalCallback) for callback in self.callbacks)
            track[RUN_RECORD] = RunRecord(
                self.callback_options(), Path(self.save_path) / "best_model.zip" if evaluates else None
            )
        return track

    def learn(self, model: Any) -> None:
        """Train ``model`` for ``n_timesteps`` (a resumed run: to the checkpoint's total, its counters and
        schedules continued), checkpointing every ``checkpoint_every`` updates and at a Ctrl-C; after
        a Ctrl-C the model is saved (as RL-Zoo does) and :class:`RunInterrupted` raised.

        A failure before the first timestep (e.g. ``-tb`` without tensorboard installed) removes the run's
        folder, as a failure in :meth:`setup_experiment` does, and is raised."""
        timesteps = model.num_timesteps
        try:
            self._learn(model)
        except RunInterrupted:
            raise
        except Exception:
            if model.num_timesteps == timesteps:
                self._remove_run_folder()
            raise

    def _learn(self, model: Any) -> None:
        if self.algo == "ars":  # RL-Zoo's own case (asynchronous evaluation); no checkpoints
            self.announce_run(model)
            super().learn(model)
            return
        checkpoint, keeper = self._checkpoint, None
        if self.checkpoint_every or checkpoint is not None or isinstance(model, OffPolicyAlgorithm):
            keeper = ZooCheckpoints(
                Path(self.save_path) / "checkpoints",
                self.checkpoint_every or NEVER,
                track=self._tracked(),
                resume_from=checkpoint,
            )
            self.callbacks.append(keeper)
        if checkpoint is not None:
            self.n_timesteps = checkpoint.remaining_timesteps
        self.announce_run(model)
        kwargs: dict[str, Any] = {"callback": self.callbacks} if self.callbacks else {}
        if self.log_interval != -1:  # RL-Zoo's -1: SB3's default; below -1: no logging
            kwargs["log_interval"] = self.log_interval if self.log_interval > -1 else None
        if checkpoint is not None:
            kwargs["reset_num_timesteps"] = False
        interrupted = False
        try:
            with stop_at_next_iteration(keeper) if keeper is not None else contextlib.nullcontext():
                model.learn(self.n_timesteps, **kwargs)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            if self.callbacks:
                self.callbacks[0].on_training_end()  # as RL-Zoo: ends a progress bar after an interruption
            with contextlib.suppress(EOFError):
                model.env.close()
        if interrupted:
            self.save_trained_model(model)
            newest = keeper.last_path if keeper is not None else None
            raise RunInterrupted(newest or (checkpoint.path if checkpoint is not None else None))

    def announce_run(self, model: Any) -> sizing.RunSize | None:
        """Print the run's size, the torch threads, and (unless the run is short) its estimated duration
        (off-policy algorithms: ours, td3, ddpg, sac, ...)."""
        if not isinstance(model, OffPolicyAlgorithm):
            return None
        evaluation = next((c for c in self.callbacks if isinstance(c, EvalCallback)), None)
        eval_limit = sizing.episode_limit(evaluation.eval_env) if evaluation is not None else None
        size = sizing.run_size(
            model,
            self.n_timesteps,
            evaluation.eval_freq if evaluation is not None else 0,
            evaluation.n_eval_episodes if evaluation is not None else 0,
            eval_limit,
            None if is_unbiased(model) else sizing.episode_limit(model.env),
            done_timesteps=self._checkpoint.num_timesteps if self._checkpoint is not None else 0,
        )
        print(f"Run size: {size.describe()}")
        self._print_estimate(model, size, lambda rates: f"Estimated duration: {rates.describe(size)}")
        return size

    def _print_estimate(self, model: Any, size: sizing.RunSize, line: Any) -> sizing.Rates | None:
        threads = f"{th.get_num_threads()} torch thread(s)"
        if size.updates <= self.short_run_updates and size.max_eval_steps <= 50 * self.short_run_updates:
            print(f"A short run ({threads}): no duration probe")
            return None
        if not self.estimate_duration:
            return None
        with sizing.preserved_random_state():
            env, eval_env = self.create_envs(1, no_log=True), self.create_envs(1, eval_env=True)
            try:
                rates = sizing.probe_rates(model, env, eval_env, self.probe_seconds)
            except Exception as error:  # an estimate must not stop the run
                warn(f"no duration estimate, the probe failed ({type(error).__name__}: {error})")
                return None
            finally:
                env.close()
                eval_env.close()
        print(f"{line(rates)}, on this machine with {threads}, from a timed probe", flush=True)
        return rates
