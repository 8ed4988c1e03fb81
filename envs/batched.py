"""Vectorised models of the environments' dynamics: what UAD3 and UDDPG need (Algorithm 2).

UAD3 samples N states IID over the state space, takes one step from each of them with N
actions at once ("virtual agents") and learns from exactly those N transitions. Every
environment used with it therefore needs a :class:`BatchedModel`: an IID state sampler and
a batched one-step transition that is exactly the environment's own ``step``.

This package's environments are written so that the two cannot drift apart: each one's
dynamics, reward and termination are a single *kernel* (:meth:`KernelModel.transition`)
written over state columns with a small math backend, run on numpy columns of shape ``(n,)``
by :meth:`KernelModel.step` and on Python floats by the environment's ``step`` (numpy
ufuncs on one-element arrays cost far more than the arithmetic; see ``benchmarks/env_speed.py``).

:func:`get_batched_model` finds the model of any environment: an id, a gymnasium ``Env``
or an SB3 ``VecEnv``. It composes the env's action and reward wrappers with the model
(:class:`WrappedBatchedModel`), so that the model steps as the wrapped env does, skips those
that change nothing in one step (``TimeLimit``, ``Monitor``, ...) and refuses the others by name
(:class:`UnsupportedWrapperError`).
"""

from __future__ import annotations

import abc
import inspect
import math
import re
from collections.abc import Callable, Sequence
from typing import Any, TypeVar, cast

import gymnasium as gym
import numpy as np

__all__ = [
    "ARRAY",
    "SCALAR",
    "BatchedModel",
    "KernelModel",
    "NoBatchedModelError",
    "UnsupportedWrapperError",
    "WrappedBatchedModel",
    "get_batched_model",
    "register_batched_model",
]


class BatchedModel(abc.ABC):
    """Vectorised, plain-numpy model of an environment's dynamics (what UAD3/UDDPG need).

    States are ``float64`` arrays of shape ``(n, state_dim)``; observations are ``float32``
    arrays of shape ``(n, obs_dim)``; actions are in the environment's own units, shape
    ``(n, act_dim)``, and are clipped to the action space exactly as the environment's
    ``step`` clips them. Models of tasks with random dynamics (the robot arm's moving goal)
    also accept an ``rng`` keyword in :meth:`step`; without it they use their own generator
    ``model.rng``.
    """

    observation_space: gym.spaces.Box  # same as the env's
    action_space: gym.spaces.Box  # same as the env's (env action units)
    state_dim: int

    @abc.abstractmethod
    def sample_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, state_dim)`` float64 states drawn IID from the model's documented distribution."""

    @abc.abstractmethod
    def observe(self, states: np.ndarray) -> np.ndarray:
        """``(n, obs_dim)`` float32 observations of ``states``."""

    @abc.abstractmethod
    def step(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One step from each state: ``(next_states, next_obs, rewards, terminated)``.

        ``next_states`` is ``(n, state_dim)`` float64, ``next_obs`` ``(n, obs_dim)`` float32,
        ``rewards`` ``(n,)`` float64 and ``terminated`` ``(n,)`` bool.
        """

    @abc.abstractmethod
    def states_from_observations(self, obs: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`observe` (the observations of all these tasks are Markov)."""

    def sample_observations(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Observations of ``n`` IID sampled states."""
        return self.observe(self.sample_states(n, rng))


class NoBatchedModelError(TypeError):
    """The environment has no batched model: no ``batched_model()`` method, none registered."""


# ----------------------------------------------------------------------------------------
# Math backends: one kernel, two kinds of numbers
# ----------------------------------------------------------------------------------------
class ScalarMath:
    """Operations on one state held as Python floats (each environment's own ``step``).

    Kernels use only arithmetic, comparisons, ``&``, ``|``, ``abs`` and the functions
    below, never ``and``/``or``/``not``/``if``, so the same code runs on numpy columns.
    """

    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    sqrt = staticmethod(math.sqrt)
    hypot = staticmethod(math.hypot)
    minimum = staticmethod(min)
    maximum = staticmethod(max)

    @staticmethod
    def clip(x: float, low: float, high: float) -> float:
        return low if x < low else (high if x > high else x)

    @staticmethod
    def where(condition: bool, x: Any, y: Any) -> Any:
        return x if condition else y

    @staticmethod
    def logical_not(x: bool) -> bool:
        return not x

    @staticmethod
    def random(rng: np.random.Generator, k: int, like: float) -> list[float]:
        """``k`` draws uniform on ``[0, 1)``, one per column (one state)."""
        return rng.random(k).tolist()


class ArrayMath:
    """The same operations on numpy columns of shape ``(n,)`` (the batched model)."""

    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    sqrt = staticmethod(np.sqrt)
    hypot = staticmethod(np.hypot)
    minimum = staticmethod(np.minimum)
    maximum = staticmethod(np.maximum)
    clip = staticmethod(np.clip)
    where = staticmethod(np.where)
    logical_not = staticmethod(np.logical_not)

    @staticmethod
    def random(rng: np.random.Generator, k: int, like: np.ndarray) -> list[np.ndarray]:
        """``k`` columns of draws uniform on ``[0, 1)``, shaped like the column ``like``; drawn
        state after state, so a batch of one draws the same numbers as :class:`ScalarMath`."""
        return list(rng.random((like.shape[0], k)).T)


SCALAR = ScalarMath()
ARRAY = ArrayMath()


class KernelModel(BatchedModel):
    """A :class:`BatchedModel` whose dynamics are one kernel shared with its environment.

    Subclasses write :meth:`transition` and :meth:`observation` once, over a sequence of
    state columns ``s`` and action columns ``a`` (Python floats or numpy ``(n,)`` arrays)
    with the math backend ``m`` (:data:`SCALAR` or :data:`ARRAY`). This class validates
    inputs and runs the kernel on a batch (:meth:`step`, :meth:`observe`) or on one state
    (:meth:`step_one`, used by :class:`~sb3_ad3.envs.base.ModelEnv`). Actions reach the
    kernel unclipped (but finite); each kernel clips them itself, as gymnasium's code does.
    """

    def __init__(self, observation_space: gym.spaces.Box, action_space: gym.spaces.Box, state_dim: int):
        self.observation_space = observation_space
        self.action_space = action_space
        self.state_dim = int(state_dim)
        self.obs_dim = int(observation_space.shape[0])
        self.act_dim = int(action_space.shape[0])
        self._action_shape = (self.act_dim,)
        #: the generator of :meth:`step` when no ``rng`` is given (random dynamics only)
        self.rng = np.random.default_rng()

    # -- the kernel ---------------------------------------------------------------------
    @abc.abstractmethod
    def transition(
        self, s: Sequence[Any], a: Sequence[Any], m: ScalarMath | ArrayMath, rng: np.random.Generator
    ) -> tuple[Sequence[Any], Any, Any, Any]:
        """``(next_state_columns, reward, terminated, extra)``; ``extra`` feeds the env's ``info``."""

    @abc.abstractmethod
    def observation(self, s: Sequence[Any], m: ScalarMath | ArrayMath) -> Sequence[Any]:
        """The observation's columns."""

    # -- batched API --------------------------------------------------------------------
    def check_states(self, states: Any) -> np.ndarray:
        states = np.asarray(states, dtype=np.float64)
        if states.ndim != 2 or states.shape[1] != self.state_dim:
            raise ValueError(f"{type(self).__name__}: states must have shape (n, {self.state_dim}), got {states.shape}")
        if not np.isfinite(states).all():
            raise ValueError(f"{type(self).__name__}: states contain NaN or infinite values")
        return states

    def check_actions(self, actions: Any, n: int) -> np.ndarray:
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (n, self.act_dim):
            raise ValueError(
                f"{type(self).__name__}: actions must have shape (n, {self.act_dim}) with n = {n} states, "
                f"got {actions.shape}"
            )
        if not np.isfinite(actions).all():
            bad = actions[~np.isfinite(actions).all(axis=1)][0]
            raise ValueError(f"{type(self).__name__}: actions contain NaN or infinite values, e.g. {bad}")
        return actions

    def step(
        self, states: np.ndarray, actions: np.ndarray, rng: np.random.Generator | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        states = self.check_states(states)
        n = states.shape[0]
        actions = self.check_actions(actions, n)
        next_columns, reward, terminated, _ = self.transition(
            list(states.T), list(actions.T), ARRAY, self.rng if rng is None else rng
        )
        next_states = np.empty((n, self.state_dim), dtype=np.float64)
        for j, column in enumerate(next_columns):
            next_states[:, j] = column
        rewards = np.empty(n, dtype=np.float64)
        rewards[:] = reward
        dones = np.empty(n, dtype=bool)
        dones[:] = terminated
        return next_states, self._observe_columns(next_columns, n), rewards, dones

    def observe(self, states: np.ndarray) -> np.ndarray:
        states = self.check_states(states)
        return self._observe_columns(list(states.T), states.shape[0])

    def _observe_columns(self, columns: Sequence[Any], n: int) -> np.ndarray:
        obs = np.empty((n, self.obs_dim), dtype=np.float32)
        for j, column in enumerate(self.observation(columns, ARRAY)):
            obs[:, j] = column
        return obs

    # -- one state (the environment's own step) -------------------------------------------
    def check_action(self, action: Any) -> list[float]:
        """One action as a list of finite Python floats (not clipped: the kernel clips)."""
        if type(action) is not np.ndarray:
            action = np.asarray(action, dtype=np.float64)
        if action.shape != self._action_shape:
            raise ValueError(f"{type(self).__name__}: action must have shape {self._action_shape}, got {action.shape}")
        values = action.tolist()
        for value in values:
            if not math.isfinite(value):
                raise ValueError(f"{type(self).__name__}: action contains NaN or infinite values: {values}")
        return values

    def step_one(
        self, state: Sequence[float], action: list[float], rng: np.random.Generator
    ) -> tuple[Sequence[float], np.ndarray, float, bool, Any]:
        """The kernel on one state of Python floats: ``(next_state, obs, reward, terminated, extra)``."""
        next_state, reward, terminated, extra = self.transition(state, action, SCALAR, rng)
        obs = np.array(self.observation(next_state, SCALAR), dtype=np.float32)
        return next_state, obs, float(reward), bool(terminated), extra

    def observe_one(self, state: Sequence[float]) -> np.ndarray:
        return np.array(self.observation(state, SCALAR), dtype=np.float32)


# ----------------------------------------------------------------------------------------
# Finding an environment's model
# ----------------------------------------------------------------------------------------
_REGISTRY: dict[type, Callable[[Any], BatchedModel]] = {}

EnvT = TypeVar("EnvT", bound=gym.Env)


def register_batched_model(env_class: type[EnvT], factory: Callable[[EnvT], BatchedModel]) -> None:
    """Make :func:`get_batched_model` build ``factory(unwrapped_env)`` for ``env_class`` (and subclasses).

    Use it for environments you cannot give a ``batched_model()`` method; the factory must
    return a model configured like the env instance it receives.
    """
    if not isinstance(env_class, type):
        raise TypeError(f"env_class must be a class, got {env_class!r}")
    if not callable(factory):
        raise TypeError(f"factory must be callable, got {factory!r}")
    _REGISTRY[env_class] = factory


def _model_of(unwrapped: gym.Env) -> BatchedModel:
    """The model of an unwrapped env: its ``batched_model()`` method, else a registered factory."""
    method = getattr(unwrapped, "batched_model", None)
    if callable(method):
        return method()
    for cls in type(unwrapped).__mro__:
        factory = _REGISTRY.get(cls)
        if factory is not None:
            return factory(unwrapped)
    spec = getattr(unwrapped, "spec", None)
    name = spec.id if spec is not None else type(unwrapped).__name__
    raise NoBatchedModelError(
        f"environment {name} ({type(unwrapped).__module__}.{type(unwrapped).__qualname__}) has no batched model: "
        "its unwrapped env defines no batched_model() method and no model is registered for its class "
        "(add a batched_model() method returning a BatchedModel, or call "
        "sb3_ad3.envs.register_batched_model(env_class, factory)); UAD3 and UDDPG need one to sample "
        "IID states and step them in a batch"
    )


class UnsupportedWrapperError(NoBatchedModelError):
    """A wrapper of the environment changes its steps in a way the batched model cannot reproduce."""


# Wrappers that leave one step from a given state as it is (bookkeeping, episode limits, rendering);
# TimeLimit's subclasses too (RL-Zoo replaces gymnasium's TimeLimit by its PatchedTimeLimit, which only
# changes how a truncation is reported)
_HARMLESS_WRAPPERS: tuple[type, ...] = (
    gym.wrappers.OrderEnforcing,
    gym.wrappers.PassiveEnvChecker,
    gym.wrappers.RecordEpisodeStatistics,
    gym.wrappers.RecordVideo,
    gym.wrappers.HumanRendering,
    gym.wrappers.RenderCollection,
)
_COMPOSED = "TransformAction, RescaleAction, ClipAction, TransformReward, ClipReward, NormalizeReward (frozen)"
_SKIPPED = "TimeLimit, OrderEnforcing, PassiveEnvChecker, RecordEpisodeStatistics, SB3's Monitor, render wrappers"


_HARMLESS_NAMES = ("TimeLimit", "PatchedTimeLimit")  # in a worker process only the names are known


def _harmless_wrappers() -> tuple[type, ...]:
    from stable_baselines3.common.monitor import Monitor

    return (*_HARMLESS_WRAPPERS, Monitor)


def _is_harmless(wrapper: gym.Wrapper, harmless: tuple[type, ...]) -> bool:
    if type(wrapper) in harmless:
        return True
    # gymnasium's TimeLimit and its subclasses, whichever class gymnasium.wrappers.TimeLimit is now
    return any(c.__qualname__ == "TimeLimit" and c.__module__.startswith("gymnasium.") for c in type(wrapper).__mro__)


def _refuse(wrapper: Any, why: str) -> UnsupportedWrapperError:
    cls = type(wrapper)
    return UnsupportedWrapperError(
        f"the environment is wrapped in {cls.__name__} ({cls.__module__}.{cls.__qualname__}), {why}. The batched "
        f"model composes {_COMPOSED} and skips {_SKIPPED}; remove the wrapper, or give the unwrapped env a "
        "batched_model() of the wrapped dynamics"
    )


def _frozen_normalize_reward(wrapper: gym.wrappers.NormalizeReward) -> Callable[[np.ndarray], np.ndarray]:
    def scale(rewards: np.ndarray) -> np.ndarray:
        if wrapper.update_running_mean:
            raise _refuse(wrapper, "whose statistics were unfrozen after the batched model was built")
        return rewards / np.sqrt(wrapper.return_rms.var + wrapper.epsilon)

    return scale


def _action_transform(wrapper: gym.wrappers.TransformAction) -> Callable[[np.ndarray], np.ndarray]:
    if type(wrapper) in (gym.wrappers.RescaleAction, gym.wrappers.ClipAction):
        return wrapper.func  # affine map / clip with per-dimension bounds: the same on a batch as on each row
    return lambda actions: np.stack([np.asarray(wrapper.action(row)) for row in actions])


def _reward_transform(wrapper: gym.wrappers.TransformReward) -> Callable[[np.ndarray], np.ndarray]:
    return lambda rewards: np.array([wrapper.reward(reward) for reward in rewards], dtype=np.float64)


class WrappedBatchedModel(BatchedModel):
    """The batched model of an environment under action and reward wrappers.

    ``step`` takes actions in the wrapped env's units, passes them through each action
    wrapper's own transformation (outermost first, as the wrapped env's ``step`` does), steps
    the env's model, and passes the rewards through each reward wrapper's (innermost first).
    States, observations and sampling are the model's (observation wrappers are refused).
    Other attributes (the task's configuration) are read from :attr:`model`.
    """

    def __init__(
        self,
        model: BatchedModel,
        action_space: gym.spaces.Box,
        action_transforms: Sequence[Callable[[np.ndarray], np.ndarray]],
        reward_transforms: Sequence[Callable[[np.ndarray], np.ndarray]],
        wrappers: Sequence[str],
    ):
        #: the model of the unwrapped env
        self.model = model
        self.observation_space = model.observation_space
        self.action_space = action_space
        self.state_dim = model.state_dim
        #: names of the composed wrappers, outermost first
        self.wrappers = tuple(wrappers)
        self._action_transforms = tuple(action_transforms)
        self._reward_transforms = tuple(reward_transforms)
        self._model_takes_rng = "rng" in inspect.signature(model.step).parameters

    def __getattr__(self, name: str) -> Any:
        if name == "model":  # not set yet (copy, unpickling)
            raise AttributeError(name)
        return getattr(self.model, name)

    def __repr__(self) -> str:
        return f"WrappedBatchedModel({type(self.model).__name__}, wrappers={list(self.wrappers)})"

    def sample_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self.model.sample_states(n, rng)

    def observe(self, states: np.ndarray) -> np.ndarray:
        return self.model.observe(states)

    def states_from_observations(self, obs: np.ndarray) -> np.ndarray:
        return self.model.states_from_observations(obs)

    def step(
        self, states: np.ndarray, actions: np.ndarray, rng: np.random.Generator | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        actions = np.asarray(actions)
        if actions.ndim != 2 or actions.shape[1:] != self.action_space.shape:
            raise ValueError(
                f"{self!r}: actions must have shape (n, {self.action_space.shape[0]}), got {actions.shape}"
            )
        for transform in self._action_transforms:
            actions = transform(actions)
        kwargs = {"rng": rng} if rng is not None and self._model_takes_rng else {}
        next_states, next_obs, rewards, terminated = self.model.step(states, actions, **kwargs)
        for transform in self._reward_transforms:
            rewards = transform(rewards)
        return next_states, next_obs, np.asarray(rewards, dtype=np.float64), terminated


def _compose(env: gym.Env) -> tuple[gym.Env, list[Callable], list[Callable], list[str]]:
    """Walk ``env``'s wrappers: the unwrapped env, the action and reward transformations, their names."""
    harmless = _harmless_wrappers()
    action_transforms: list[Callable] = []  # outermost first: the order a step applies them
    reward_transforms: list[Callable] = []  # innermost first
    names: list[str] = []
    while isinstance(env, gym.Wrapper):
        cls = type(env)
        if _is_harmless(env, harmless):
            pass
        elif isinstance(env, gym.wrappers.TransformAction) and cls.step is gym.ActionWrapper.step:
            action_transforms.append(_action_transform(env))
            names.append(cls.__name__)
        elif isinstance(env, gym.wrappers.TransformReward) and cls.step is gym.RewardWrapper.step:
            reward_transforms.insert(0, _reward_transform(env))
            names.append(cls.__name__)
        elif type(env) is gym.wrappers.NormalizeReward:
            if env.update_running_mean:
                raise _refuse(
                    env,
                    "whose reward scale follows the discounted return of the episodes it sees, which IID virtual "
                    "agents do not have (freeze its statistics, env.update_running_mean = False, to use them as a "
                    "fixed scale)",
                )
            reward_transforms.insert(0, _frozen_normalize_reward(env))
            names.append(cls.__name__)
        elif isinstance(env, gym.ObservationWrapper):
            raise _refuse(env, "an observation wrapper (the virtual agents observe the model's states directly)")
        else:
            raise _refuse(env, "which the virtual agents' model cannot reproduce")
        env = env.env
    return env, action_transforms, reward_transforms, names


def _refuse_vec_wrappers(venv: Any) -> Any:
    """The VecEnv under SB3's VecEnv wrappers, refusing those that change a step.

    ``VecNormalize`` is the algorithm's (SB3 hands it to them as ``_vec_normalize_env``: the
    unbiased algorithms normalise the virtual agents' observations with it), not the model's.
    """
    from stable_baselines3.common.vec_env import VecCheckNan, VecEnvWrapper, VecMonitor, VecNormalize, VecVideoRecorder

    while isinstance(venv, VecEnvWrapper):
        if type(venv) not in (VecMonitor, VecCheckNan, VecNormalize, VecVideoRecorder):
            cls = type(venv)
            raise UnsupportedWrapperError(
                f"the VecEnv is wrapped in {cls.__name__} ({cls.__module__}.{cls.__qualname__}), which the virtual "
                "agents' model cannot reproduce (it skips VecMonitor, VecCheckNan, VecVideoRecorder, and leaves "
                "VecNormalize to the algorithm)"
            )
        venv = venv.venv
    return venv


def _wrapper_names_in_worker(venv: Any, unwrapped: gym.Env) -> list[str]:
    """Class names of the first sub-environment's wrappers, outermost first (from ``str(env)``,
    ``<Wrapper<...<Env<id>>>>``, which a worker process can send back where the wrappers themselves
    may not pickle)."""
    names = re.findall(r"<(\w+)", venv.env_method("__str__", indices=[0])[0])
    base = type(unwrapped).__name__
    return names[: names.index(base)] if base in names else names


def get_batched_model(env: Any) -> BatchedModel:
    """The batched model of ``env``, wrappers included.

    Accepts an env id string, a gymnasium Env, or an SB3 VecEnv (DummyVecEnv/SubprocVecEnv,
    under VecNormalize/VecMonitor wrappers: the first sub-environment is asked; with
    SubprocVecEnv the model is built from a pickled copy). The model is that of the unwrapped
    env: ``env.unwrapped.batched_model()`` when the unwrapped env defines it, otherwise a model
    registered for its class (gymnasium's ``PendulumEnv`` and ``Continuous_MountainCarEnv`` are
    registered by this package), built from that instance.

    The env's wrappers are composed with it, so that the model's step is the wrapped env's:
    TimeLimit, OrderEnforcing, PassiveEnvChecker, RecordEpisodeStatistics, SB3's Monitor and the
    render wrappers change nothing in one step and are skipped; ``TransformAction`` (so
    ``RescaleAction`` and ``ClipAction``) and ``TransformReward`` (``ClipReward``) are applied
    to the actions and rewards of every step, and ``NormalizeReward`` with frozen statistics
    (``update_running_mean = False``) scales the rewards as it does. The result is then a
    :class:`WrappedBatchedModel` whose ``action_space`` is the wrapped env's. Any other wrapper,
    NormalizeReward still learning its scale, and (in a SubprocVecEnv, whose wrappers stay in
    the worker) any wrapper that is not skipped, raise :class:`UnsupportedWrapperError`,
    naming it.

    :raises NoBatchedModelError: when the unwrapped env has no model, or a wrapper cannot be composed
        (:class:`UnsupportedWrapperError`, a subclass).
    """
    if isinstance(env, str):
        made = gym.make(env)
        try:
            return get_batched_model(made)
        finally:
            made.close()

    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

    if isinstance(env, VecEnv):
        venv = _refuse_vec_wrappers(env)
        if not isinstance(venv, DummyVecEnv):
            unwrapped = venv.get_attr("unwrapped", indices=[0])[0]
            harmless = {cls.__name__ for cls in _harmless_wrappers()} | set(_HARMLESS_NAMES)
            for name in _wrapper_names_in_worker(venv, unwrapped):
                if name not in harmless:
                    raise UnsupportedWrapperError(
                        f"the environments of the {type(venv).__name__} are wrapped in {name}, whose transformation "
                        "stays in the worker processes: the virtual agents' model can compose it in this process "
                        "only, with a DummyVecEnv (it skips " + _SKIPPED + " anywhere)"
                    )
            return _model_of(unwrapped)
        top: gym.Env = venv.envs[0]
    elif isinstance(env, gym.Env):
        top = env
    else:
        raise NoBatchedModelError(
            f"{env!r} is neither an environment id, a gymnasium Env nor an SB3 VecEnv, so it has no batched model"
        )
    unwrapped, action_transforms, reward_transforms, names = _compose(top)
    model = _model_of(unwrapped)
    if not names:
        return model
    action_space = cast(gym.spaces.Box, top.action_space)  # the models are of continuous-action tasks
    return WrappedBatchedModel(model, action_space, action_transforms, reward_transforms, names)
