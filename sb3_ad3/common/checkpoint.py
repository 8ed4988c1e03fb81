"""Checkpoints that continue a training run exactly: the same parameters, bit for bit, as a run never stopped.

SB3 saves a model (``model.save``) and, separately, its replay buffer (``save_replay_buffer``); continuing
from those is approximate, because a run also depends on the random streams it draws from, the state of its
env in the middle of an episode, and the state of its callbacks. A checkpoint here is one file holding:

- ``model.zip``: ``model.save`` (policy and target networks, every optimizer, and the algorithm's attributes:
  ``num_timesteps``, ``_n_updates``, ``_episode_num``, ``_total_timesteps``, ``_current_progress_remaining``,
  ``_last_obs``, ``_last_original_obs``, ``_last_episode_starts``, ``ep_info_buffer``, the action noise with
  its decay step, UAD3/UDDPG's virtual-agent generator at its position);
- ``replay_buffer.pkl``: the replay buffer (its arrays, ``pos`` and ``full``); none for UAD3/UDDPG, whose
  one-iteration batch is drawn anew every iteration;
- ``env.pkl``: the training ``VecEnv`` as a whole, pickled: every wrapper's and the base env's attributes
  (the physical state, ``TimeLimit``'s step count, ``Monitor``'s episode counters, ``VecNormalize``'s
  statistics) and every env's ``np_random``. An env that cannot be pickled is left out (the reason is
  recorded) and the resumed run starts a new episode;
- ``state.pkl``: the random states of Python, NumPy, torch (and CUDA), the model's action and observation
  spaces' generators, the virtual-agent generator, and the state of the tracked callbacks
  (:meth:`state_dict`: evaluation and overestimation histories, their schedules and generators);
- ``manifest.json``: the SHA-256 of every member, checked on loading.

A checkpoint is taken at an iteration boundary (at the start of ``collect_rollouts``, after the previous
``train()``), written to ``<name>.tmp``, flushed to disk and renamed (``os.replace``), so a run killed while
writing leaves the previous checkpoints intact. Loading a folder takes its newest checkpoint that reads
back whole; a damaged one gets a warning naming it, is renamed ``*.corrupt`` (kept) and the one before is
used.

    from sb3_ad3.common.checkpoint import TrainingCheckpointCallback, resume

    checkpoints = TrainingCheckpointCallback("run/checkpoints", every_updates=10_000, track={"eval": eval_cb})
    model.learn(total_timesteps, callback=[eval_cb, checkpoints])
    # killed; later, in a new process, with a new eval_cb built as before:
    model = resume("run/checkpoints", callback=[eval_cb], track={"eval": eval_cb})
"""

from __future__ import annotations

import copy
import hashlib
import io
import json
import math
import os
import pickle
import random
import re
import warnings
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import cloudpickle
import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback
from stable_baselines3.common.monitor import ResultsWriter
from stable_baselines3.common.type_aliases import MaybeCallback

from sb3_ad3.common.utils import atomic_open, load_class
from sb3_ad3.common.virtual_agents import VirtualAgentBatch

__all__ = [
    "Checkpoint",
    "CheckpointError",
    "CorruptCheckpointError",
    "TrainingCheckpointCallback",
    "find_checkpoints",
    "load_checkpoint",
    "resume",
    "save_checkpoint",
]

FORMAT_VERSION = 1
_NAME = re.compile(r"^(?P<prefix>.+)_(?P<updates>\d+)_updates\.zip$")
_MEMBERS = ("model.zip", "replay_buffer.pkl", "env.pkl", "state.pkl")


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: missing, truncated, corrupt, or of another run."""


class CorruptCheckpointError(CheckpointError):
    """A checkpoint file that does not read back whole (truncated, or not matching its checksums)."""


# --------------------------------------------------------------------------------------------------
# Random states
# --------------------------------------------------------------------------------------------------


def _global_rng_states() -> dict[str, Any]:
    states: dict[str, Any] = {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": th.get_rng_state(),
    }
    if th.cuda.is_available() and th.cuda.is_initialized():
        states["cuda"] = th.cuda.get_rng_state_all()
    return states


def _set_global_rng_states(states: Mapping[str, Any]) -> None:
    random.setstate(states["python"])
    np.random.set_state(states["numpy"])
    th.set_rng_state(states["torch"])
    if "cuda" in states and th.cuda.is_available():
        th.cuda.set_rng_state_all(states["cuda"])


def _generator_state(generator: np.random.Generator) -> dict[str, Any]:
    return cast(dict[str, Any], copy.deepcopy(generator.bit_generator.state))  # numpy types it as a Mapping


def _restore_generator(generator: np.random.Generator, state: Any) -> None:
    """Put ``state`` (a bit generator's ``state`` dict, or a whole ``Generator`` as older checkpoints hold) back
    into ``generator`` in place."""
    if isinstance(state, np.random.Generator):
        state = state.bit_generator.state
    generator.bit_generator.state = copy.deepcopy(state)


def _model_rng_states(model: BaseAlgorithm) -> dict[str, Any]:
    # gymnasium's public ``np_random`` of each space (made, unseeded, on first use) and its position
    states: dict[str, Any] = {
        "action_space": _generator_state(model.action_space.np_random),
        "observation_space": _generator_state(model.observation_space.np_random),
    }
    if hasattr(model, "_virtual_rng"):  # UAD3, UDDPG: the virtual agents' states, noise and dynamics
        states["virtual_agents"] = copy.deepcopy(model._virtual_rng)
    return states


def _set_model_rng_states(model: BaseAlgorithm, states: Mapping[str, Any]) -> None:
    # ``load`` reseeds the spaces with the model's seed (``_setup_model``); put their positions back
    for name in ("action_space", "observation_space"):
        if states[name] is not None:
            _restore_generator(getattr(model, name).np_random, states[name])
    if "virtual_agents" in states:
        model._virtual_rng = copy.deepcopy(states["virtual_agents"])  # type: ignore[attr-defined]


# --------------------------------------------------------------------------------------------------
# Tracked objects (callbacks)
# --------------------------------------------------------------------------------------------------


#: what SB3's EvalCallback (RL-Zoo's evaluation) carries from one evaluation to the next
_EVAL_CALLBACK_STATE = (
    "evaluations_results",
    "evaluations_timesteps",
    "evaluations_length",
    "evaluations_successes",
    "best_mean_reward",
    "last_mean_reward",
)


def vec_env_random_state(vec_env: Any) -> dict[str, Any] | None:
    """The generator of every env of a ``DummyVecEnv`` (also under VecEnv wrappers) and the seeds and
    options it holds for its next ``reset``; None for other VecEnvs. A copy."""
    inner = getattr(vec_env, "unwrapped", None)
    envs = getattr(inner, "envs", None)
    if envs is None:
        return None
    # The pending seeds and options are SB3's private ``_seeds`` and ``_options``: SB3 has no public reader, and without
    # them a resumed run differs (tests/test_checkpoint.py's exact zoo resume): an env rebuilt and seeded on resume
    # would reseed at its next reset over the generators put back here.
    return copy.deepcopy(
        {
            "generators": [env.unwrapped.np_random for env in envs],  # gymnasium's public generator of each env
            "seeds": getattr(inner, "_seeds", None),
            "options": getattr(inner, "_options", None),
        }
    )


def set_vec_env_random_state(vec_env: Any, state: dict[str, Any] | None) -> None:
    """Put back :func:`vec_env_random_state` (nothing for None)."""
    if state is None:
        return
    inner = vec_env.unwrapped
    if len(state["generators"]) != len(inner.envs):
        raise ValueError(f"the saved VecEnv had {len(state['generators'])} envs, this one {len(inner.envs)}")
    state = copy.deepcopy(state)
    for env, generator in zip(inner.envs, state["generators"], strict=True):
        if generator is not None:
            env.unwrapped.np_random = generator  # gymnasium's public setter
    for key in ("seeds", "options"):
        if state[key] is not None:
            setattr(inner, f"_{key}", state[key])


def _object_state(obj: Any) -> Any:
    if hasattr(obj, "state_dict"):
        return obj.state_dict()
    if isinstance(obj, BaseCallback):
        # callbacks without state (e.g. NoiseDecayCallback): their call count (SB3 counts frequencies in calls)
        state: dict[str, Any] = {"n_calls": obj.n_calls}
        if isinstance(obj, EvalCallback):
            state.update({key: getattr(obj, key) for key in _EVAL_CALLBACK_STATE if hasattr(obj, key)})
            state["eval_env"] = vec_env_random_state(obj.eval_env)  # its episodes continue their streams
        return copy.deepcopy(state)
    raise TypeError(f"cannot checkpoint {type(obj).__name__}: it has no state_dict()/load_state_dict()")


def _load_object_state(obj: Any, state: Any) -> None:
    if hasattr(obj, "load_state_dict"):
        obj.load_state_dict(state)
    elif isinstance(obj, BaseCallback):
        obj.n_calls = int(state["n_calls"])
        if isinstance(obj, EvalCallback):
            for key in _EVAL_CALLBACK_STATE:
                if key in state:
                    setattr(obj, key, state[key])
            set_vec_env_random_state(obj.eval_env, state["eval_env"])
    else:
        raise TypeError(f"cannot restore {type(obj).__name__}: it has no load_state_dict()")


# --------------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------------


def _class_path(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _reopen_results_writer(filename: str, extra_keys: tuple[str, ...]) -> ResultsWriter:
    """A ``Monitor`` log file, reopened to append (no second header)."""
    return ResultsWriter(filename, extra_keys=extra_keys, override_existing=False)


class _EnvPickler(cloudpickle.Pickler):
    """cloudpickle, with ``Monitor``'s open log file pickled as its name: the resumed run appends to it."""

    def reducer_override(self, obj: Any) -> Any:
        if isinstance(obj, ResultsWriter):
            # ``file_handler`` and ``logger`` are ResultsWriter's public attributes; neither it nor Monitor keeps the
            # file name or the extra keys otherwise
            return _reopen_results_writer, (obj.file_handler.name, tuple(obj.logger.fieldnames)[3:])
        return super().reducer_override(obj)


def _env_blob(model: BaseAlgorithm) -> tuple[bytes | None, str]:
    env = model.get_env()
    if env is None:
        return None, "the model has no env"
    buffer = io.BytesIO()
    try:
        _EnvPickler(buffer, protocol=pickle.HIGHEST_PROTOCOL).dump(env)
    except Exception as error:  # e.g. SubprocVecEnv, simulators holding native handles
        return None, f"{type(env).__name__} could not be pickled ({type(error).__name__}: {error})"
    return buffer.getvalue(), ""


def _has_replay_buffer(model: BaseAlgorithm) -> bool:
    buffer = getattr(model, "replay_buffer", None)
    return buffer is not None and not isinstance(buffer, VirtualAgentBatch)


def save_checkpoint(
    model: BaseAlgorithm,
    path: str | os.PathLike[str],
    track: Mapping[str, Any] | None = None,
    total_timesteps: int | None = None,
) -> Path:
    """Write a checkpoint of ``model`` (and the ``track``-ed objects' ``state_dict()``) to ``path``, atomically.

    Call it at an iteration boundary (between ``train()`` calls), as :class:`TrainingCheckpointCallback`
    does. ``total_timesteps`` is the run's total (default: the model's ``_total_timesteps``).
    """
    path = Path(path)
    model_bytes = io.BytesIO()
    model.save(model_bytes)
    members: dict[str, bytes] = {"model.zip": model_bytes.getvalue()}
    if _has_replay_buffer(model):
        members["replay_buffer.pkl"] = pickle.dumps(model.replay_buffer, protocol=pickle.HIGHEST_PROTOCOL)  # type: ignore[attr-defined]
    env_bytes, env_note = _env_blob(model)
    if env_bytes is not None:
        members["env.pkl"] = env_bytes
    state = {
        "format_version": FORMAT_VERSION,
        "algorithm": _class_path(type(model)),
        "n_updates": int(getattr(model, "_n_updates", 0)),
        "num_timesteps": int(model.num_timesteps),
        "total_timesteps": int(model._total_timesteps if total_timesteps is None else total_timesteps),
        "env_note": env_note,
        "global_rng": _global_rng_states(),
        "model_rng": _model_rng_states(model),
        "tracked": {name: _object_state(obj) for name, obj in (track or {}).items()},
    }
    members["state.pkl"] = cloudpickle.dumps(state)
    manifest = {
        "format_version": FORMAT_VERSION,
        "sha256": {name: hashlib.sha256(data).hexdigest() for name, data in members.items()},
    }
    with atomic_open(path, "wb") as file:
        with zipfile.ZipFile(file, mode="w", compression=zipfile.ZIP_STORED) as archive:
            for name, data in members.items():
                archive.writestr(name, data)
            archive.writestr("manifest.json", json.dumps(manifest, indent=1))  # last: a whole file has it
    _fsync_dir(path.parent)
    return path


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # not every platform opens folders
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


# --------------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------------


@dataclass
class Checkpoint:
    """What :func:`load_checkpoint` read besides the model: where the run stood, and the saved states."""

    path: Path
    algorithm: str
    n_updates: int
    num_timesteps: int
    total_timesteps: int
    #: False when the env was not restored (it could not be pickled, or another env was given): the
    #: resumed run starts a new episode, and is not an exact continuation
    env_restored: bool
    env_note: str
    tracked: dict[str, Any] = field(repr=False, default_factory=dict)
    global_rng: dict[str, Any] = field(repr=False, default_factory=dict)

    @property
    def remaining_timesteps(self) -> int:
        """What to pass to ``learn(..., reset_num_timesteps=False)`` to end at the run's total."""
        return self.total_timesteps - self.num_timesteps

    def restore(self, track: Mapping[str, Any] | None = None) -> None:
        """Put back the ``track``-ed objects' states (by the names they were saved under)."""
        track = dict(track or {})
        missing = sorted(set(self.tracked) - set(track))
        unknown = sorted(set(track) - set(self.tracked))
        if missing or unknown:
            raise CheckpointError(
                f"{self.path}: the tracked objects differ from the checkpoint's: saved {sorted(self.tracked)}, "
                f"given {sorted(track)} (missing {missing}, not in the checkpoint {unknown})"
            )
        for name, obj in track.items():
            _load_object_state(obj, copy.deepcopy(self.tracked[name]))

    def restore_rng(self) -> None:
        """Put back the random states of Python, NumPy and torch as they were at the checkpoint."""
        _set_global_rng_states(self.global_rng)


def find_checkpoints(directory: str | os.PathLike[str], prefix: str | None = None) -> list[Path]:
    """The checkpoint files of ``directory``, oldest (fewest updates) first; ``.tmp`` and ``.corrupt`` files
    are not checkpoints."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    found = []
    for path in directory.iterdir():
        match = _NAME.match(path.name)
        if match and (prefix is None or match["prefix"] == prefix) and path.is_file():
            found.append((int(match["updates"]), path))
    return [path for _, path in sorted(found)]


def _read(path: Path) -> dict[str, bytes]:
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            if "manifest.json" not in names or "state.pkl" not in names or "model.zip" not in names:
                raise CorruptCheckpointError(f"{path} is not a complete checkpoint (members: {sorted(names)})")
            manifest = json.loads(archive.read("manifest.json"))
            members = {name: archive.read(name) for name in _MEMBERS if name in names}
    except CheckpointError:
        raise
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as error:
        raise CorruptCheckpointError(f"{path} is truncated or corrupt ({type(error).__name__}: {error})") from error
    expected = manifest.get("sha256", {})
    if set(expected) != set(members):
        raise CorruptCheckpointError(f"{path}: members {sorted(members)} differ from its manifest's {sorted(expected)}")
    for name, data in members.items():
        if hashlib.sha256(data).hexdigest() != expected[name]:
            raise CorruptCheckpointError(f"{path}: {name} does not match its checksum (the file is corrupt)")
    return members


def _load_one(
    path: Path, env: Any, device: str | th.device, custom_objects: dict[str, Any] | None
) -> tuple[BaseAlgorithm, Checkpoint]:
    members = _read(path)
    try:
        state = pickle.loads(members["state.pkl"])
    except Exception as error:
        raise CorruptCheckpointError(f"{path}: state.pkl cannot be read ({type(error).__name__}: {error})") from error
    if state.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: format version {state.get('format_version')}, expected {FORMAT_VERSION}")
    env_restored = env is None and "env.pkl" in members
    if env is None:
        if "env.pkl" not in members:
            raise CheckpointError(
                f"{path} holds no env ({state['env_note']}): pass env= to continue with a new episode"
            )
        env = pickle.loads(members["env.pkl"])
    elif "env.pkl" in members:
        warnings.warn(
            f"{path}: continuing with the env given instead of the checkpoint's; it starts a new episode, "
            "so the run is not an exact continuation",
            stacklevel=3,
        )
    cls = load_class(state["algorithm"])
    # Without env: ``load`` would reseed it (``set_random_seed``); it is attached below as it was saved
    model = cls.load(io.BytesIO(members["model.zip"]), env=None, device=device, custom_objects=custom_objects)
    model.set_env(env, force_reset=not env_restored)
    if "replay_buffer.pkl" in members:
        model.replay_buffer = pickle.loads(members["replay_buffer.pkl"])
        model.replay_buffer.device = model.device  # as SB3's load_replay_buffer
    _set_model_rng_states(model, state["model_rng"])
    checkpoint = Checkpoint(
        path=path,
        algorithm=state["algorithm"],
        n_updates=int(state["n_updates"]),
        num_timesteps=int(state["num_timesteps"]),
        total_timesteps=int(state["total_timesteps"]),
        env_restored=env_restored,
        env_note=state["env_note"] if "env.pkl" not in members else ("" if env_restored else "another env given"),
        tracked=state["tracked"],
        global_rng=state["global_rng"],
    )
    checkpoint.restore_rng()
    return model, checkpoint


def load_checkpoint(
    path: str | os.PathLike[str],
    env: Any = None,
    device: str | th.device = "auto",
    custom_objects: dict[str, Any] | None = None,
    prefix: str | None = None,
) -> tuple[BaseAlgorithm, Checkpoint]:
    """The model of a checkpoint file, or of the newest checkpoint of a folder that reads back whole.

    The model comes back with its env (the checkpoint's unless ``env`` is given), replay buffer and random
    states; the global random states are set as they were. Continue it with :func:`resume`, or with
    ``learn(checkpoint.remaining_timesteps, reset_num_timesteps=False)`` after ``checkpoint.restore(track)``.

    A damaged file raises :class:`CorruptCheckpointError` naming it and the reason; in a folder it gets a
    warning with that message, is renamed ``*.corrupt`` (kept) and the previous checkpoint is used. Other
    problems (no env to continue with, another format version) raise :class:`CheckpointError` at once.
    """
    path = Path(path)
    if not path.is_dir():
        if not path.exists():
            raise CheckpointError(f"no checkpoint at {path}")
        return _load_one(path, env, device, custom_objects)
    candidates = find_checkpoints(path, prefix)
    if not candidates:
        raise CheckpointError(f"no checkpoint in {path}")
    errors = []
    for candidate in reversed(candidates):
        try:
            return _load_one(candidate, env, device, custom_objects)
        except CorruptCheckpointError as error:
            errors.append(str(error))
            warnings.warn(f"{error}; falling back to the previous checkpoint", stacklevel=2)
            candidate.rename(candidate.with_name(candidate.name + ".corrupt"))
    raise CheckpointError(f"no usable checkpoint in {path}: " + "; ".join(errors))


# --------------------------------------------------------------------------------------------------
# The callback, and resuming
# --------------------------------------------------------------------------------------------------


class TrainingCheckpointCallback(BaseCallback):
    """Writes a checkpoint every ``every_updates`` gradient updates (``model._n_updates``), keeping the ``keep``
    newest, as ``<save_dir>/<name_prefix>_<updates>_updates.zip``.

    The checkpoint is written at the start of the first rollout after the update that reached the next
    multiple (an iteration boundary). Works with every SB3 off-policy algorithm (TD3, DDPG, SAC, AD3, UAD3,
    UDDPG); gSDE exploration (``use_sde``) and Ornstein-Uhlenbeck noise are not continued exactly (SB3
    resets them at the start of a rollout and of ``learn``).

    :param save_dir: folder of the checkpoints (created)
    :param every_updates: gradient updates between checkpoints; ``None``: none on a schedule (a subclass may still
        write one, e.g. when a run is interrupted)
    :param keep: how many checkpoints to keep (the newest)
    :param track: objects whose ``state_dict()`` goes into the checkpoint, by name (e.g. the evaluation and
        overestimation callbacks); SB3 callbacks without one keep their call count
    :param resume_from: the :class:`Checkpoint` this run continues: its tracked states are restored now, and
        again with the random states when training starts (after anything run in between used them)
    :param name_prefix: file names' prefix
    """

    def __init__(
        self,
        save_dir: str | os.PathLike[str],
        every_updates: int | None,
        keep: int = 2,
        track: Mapping[str, Any] | None = None,
        resume_from: Checkpoint | None = None,
        name_prefix: str = "checkpoint",
        verbose: int = 0,
    ):
        super().__init__(verbose)
        if every_updates is not None and int(every_updates) < 1:
            raise ValueError(f"every_updates must be >= 1 (or None: no scheduled checkpoints), got {every_updates}")
        if int(keep) < 1:
            raise ValueError(f"keep must be >= 1, got {keep}")
        if not re.fullmatch(r"[\w.-]+", name_prefix):
            raise ValueError(f"name_prefix must be letters, digits, '.', '-' or '_', got {name_prefix!r}")
        self.save_dir = Path(save_dir)
        self.every_updates = None if every_updates is None else int(every_updates)
        self.keep = int(keep)
        self.track = dict(track or {})
        self.name_prefix = name_prefix
        self.resume_from = resume_from
        self.last_path: Path | None = None
        self._next = self._next_after(0)
        if resume_from is not None:
            resume_from.restore(self.track)

    def _init_callback(self) -> None:
        self.save_dir.mkdir(parents=True, exist_ok=True)
        self._next = self._next_after(int(getattr(self.model, "_n_updates", 0)))

    def _next_after(self, updates: int) -> float:
        """The update count of the next scheduled checkpoint after ``updates`` (infinity: none)."""
        if self.every_updates is None:
            return math.inf
        return (updates // self.every_updates + 1) * self.every_updates

    def _on_training_start(self) -> None:
        checkpoint = self.resume_from
        if checkpoint is None:
            return
        self.resume_from = None
        if int(getattr(self.model, "_n_updates", 0)) != checkpoint.n_updates:
            raise CheckpointError(
                f"{checkpoint.path} is at update {checkpoint.n_updates}, the model at {self.model._n_updates}"
            )
        total = int(self.model._total_timesteps)
        if total != checkpoint.total_timesteps:
            raise CheckpointError(
                f"{checkpoint.path}: the run's total is {checkpoint.total_timesteps} timesteps, learn() was asked "
                f"for {total}: call learn({checkpoint.remaining_timesteps}, reset_num_timesteps=False)"
            )
        # again, after whatever ran between the constructor and now (e.g. a timed probe of the run)
        checkpoint.restore(self.track)
        checkpoint.restore_rng()

    def _on_rollout_start(self) -> None:
        updates = int(getattr(self.model, "_n_updates", 0))
        if updates >= self._next:
            self._next = self._next_after(updates)
            self.save(updates)

    def _on_step(self) -> bool:
        return True

    def save(self, updates: int | None = None) -> Path:
        """Write a checkpoint now (call at an iteration boundary) and drop the oldest beyond ``keep``."""
        updates = int(getattr(self.model, "_n_updates", 0)) if updates is None else updates
        path = self.save_dir / f"{self.name_prefix}_{updates:09d}_updates.zip"
        save_checkpoint(self.model, path, self.track)
        self.last_path = path
        for old in find_checkpoints(self.save_dir, self.name_prefix)[: -self.keep]:
            old.unlink()
        if self.verbose >= 1:
            print(f"Checkpoint at update {updates}: {path}")
        return path


def resume(
    path: str | os.PathLike[str],
    callback: MaybeCallback = None,
    track: Mapping[str, Any] | None = None,
    every_updates: int | None = None,
    keep: int = 2,
    env: Any = None,
    device: str | th.device = "auto",
    custom_objects: dict[str, Any] | None = None,
    **learn_kwargs: Any,
) -> BaseAlgorithm:
    """Continue the run of a checkpoint (file, or folder: its newest usable one) to its total, and return
    the model.

    ``callback`` are the run's other callbacks, built as for the first run; ``track`` the objects saved with
    the checkpoint, under the same names. Checkpointing continues in the checkpoint's folder, every
    ``every_updates`` (default: none further).
    """
    model, checkpoint = load_checkpoint(path, env=env, device=device, custom_objects=custom_objects)
    callbacks: list[BaseCallback] = []
    if isinstance(callback, list):
        callbacks.extend(callback)
    elif isinstance(callback, BaseCallback):
        callbacks.append(callback)
    elif callback is not None:
        raise TypeError(f"callback must be a BaseCallback or a list of them, got {type(callback).__name__}")
    match = _NAME.match(checkpoint.path.name)
    keeper = TrainingCheckpointCallback(
        checkpoint.path.parent,
        every_updates,
        keep=keep,
        track=track,
        resume_from=checkpoint,
        name_prefix=match["prefix"] if match else "checkpoint",
    )
    model.learn(
        checkpoint.remaining_timesteps,
        callback=CallbackList([*callbacks, keeper]),
        reset_num_timesteps=False,
        **learn_kwargs,
    )
    return model
