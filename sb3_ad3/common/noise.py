"""Exploration noise of Table 1: Gaussian, scale "Initial variance", decayed by Var_dr per update."""

import numpy as np
from gymnasium import spaces
from numpy.typing import DTypeLike
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.noise import ActionNoise, VectorizedActionNoise


class DecayingNormalActionNoise(ActionNoise):
    """
    Gaussian action noise whose standard deviation decays geometrically with the number of
    gradient updates: ``sigma_i = max(sigma * decay**i, min_sigma)`` (Table 1: "Initial
    variance", used as a standard deviation in action units, and Var_dr = 0.9995).

    SB3 adds action noise to the actor's output in the scaled action space [-1, 1] and then
    clips to [-1, 1]. Pass ``action_space`` to give ``sigma`` and ``min_sigma`` in the
    environment's action units (as Table 1 does): they are divided by the half-range of each
    action dimension. Without ``action_space`` they are taken in the scaled space.

    The decay is driven by the number of updates, not by calls: AD3, UAD3 and UDDPG call
    :meth:`set_num_updates` after every ``train()``; for other SB3 algorithms (TD3, DDPG) use
    :class:`NoiseDecayCallback`. The value is recomputed from the count, so it cannot drift.

    :param sigma: initial standard deviation (scalar or one per action dimension)
    :param decay: multiplicative decay per gradient update (Var_dr)
    :param min_sigma: floor of the standard deviation
    :param action_space: if given, ``sigma`` and ``min_sigma`` are in this space's units
    :param mean: mean of the noise (scaled space)
    :param dtype: dtype of the samples
    """

    def __init__(
        self,
        sigma: float | np.ndarray,
        decay: float = 0.9995,
        min_sigma: float | np.ndarray = 0.0,
        action_space: spaces.Box | None = None,
        mean: float | np.ndarray = 0.0,
        dtype: DTypeLike = np.float32,
    ) -> None:
        super().__init__()
        if not 0.0 < decay <= 1.0:
            raise ValueError(f"decay must lie in (0, 1], got {decay}")
        sigma_arr = np.asarray(sigma, dtype=np.float64)
        min_sigma_arr = np.asarray(min_sigma, dtype=np.float64)
        if np.any(sigma_arr < 0) or np.any(min_sigma_arr < 0) or not np.all(np.isfinite(sigma_arr)):
            raise ValueError(f"sigma and min_sigma must be finite and non-negative, got {sigma}, {min_sigma}")
        shape = sigma_arr.shape
        if action_space is not None:
            if not isinstance(action_space, spaces.Box):
                raise TypeError(f"action_space must be a Box, got {action_space}")
            half_range = (action_space.high.astype(np.float64) - action_space.low.astype(np.float64)) / 2.0
            if not np.all(np.isfinite(half_range)):
                raise ValueError("action_space must be bounded to convert sigma from action units")
            sigma_arr = sigma_arr / half_range
            min_sigma_arr = min_sigma_arr / half_range
            shape = action_space.shape
        self._initial_sigma = np.broadcast_to(sigma_arr, shape).astype(np.float64)
        self._min_sigma = np.broadcast_to(min_sigma_arr, shape).astype(np.float64)
        self._mean = np.broadcast_to(np.asarray(mean, dtype=np.float64), shape)
        self._decay = decay
        self._dtype = dtype
        self.num_updates = 0
        self._sigma = self._initial_sigma.copy()

    @property
    def sigma(self) -> np.ndarray:
        """Current standard deviation, in the scaled action space."""
        return self._sigma

    def bind(self, action_space: spaces.Box) -> None:
        """Give a noise built from scalars (no ``action_space``) the shape of the actions."""
        if self._initial_sigma.shape == ():
            shape = action_space.shape
            self._initial_sigma = np.broadcast_to(self._initial_sigma, shape).copy()
            self._min_sigma = np.broadcast_to(self._min_sigma, shape).copy()
            self._mean = np.broadcast_to(self._mean, shape).copy()
            self.set_num_updates(self.num_updates)

    def set_num_updates(self, num_updates: int) -> None:
        """Set the decayed scale for ``num_updates`` gradient updates done so far."""
        self.num_updates = int(num_updates)
        self._sigma = np.maximum(self._initial_sigma * self._decay**self.num_updates, self._min_sigma)

    def __call__(self) -> np.ndarray:
        return np.asarray(np.random.normal(self._mean, self._sigma), dtype=self._dtype)

    def reset(self) -> None:
        """Episodes do not reset the decay (it counts updates)."""

    def __repr__(self) -> str:
        return f"DecayingNormalActionNoise(sigma={self._sigma}, decay={self._decay}, min_sigma={self._min_sigma})"


def _decaying_noises(action_noise: ActionNoise | None) -> list[DecayingNormalActionNoise]:
    noises = list(action_noise.noises) if isinstance(action_noise, VectorizedActionNoise) else [action_noise]
    return [noise for noise in noises if isinstance(noise, DecayingNormalActionNoise)]


def bind_noise(action_noise: ActionNoise | None, action_space: spaces.Space) -> None:
    """Shape every :class:`DecayingNormalActionNoise` in ``action_noise`` like ``action_space``."""
    if isinstance(action_space, spaces.Box):
        for noise in _decaying_noises(action_noise):
            noise.bind(action_space)


def set_noise_num_updates(action_noise: ActionNoise | None, num_updates: int) -> float | None:
    """Advance every :class:`DecayingNormalActionNoise` in ``action_noise`` (also inside SB3's
    ``VectorizedActionNoise``) to ``num_updates``; return the mean current sigma, or None."""
    sigmas = []
    for noise in _decaying_noises(action_noise):
        noise.set_num_updates(num_updates)
        sigmas.append(float(np.mean(noise.sigma)))
    return float(np.mean(sigmas)) if sigmas else None


def noise_std(action_noise: ActionNoise | None, action_space: spaces.Space) -> tuple[float, float] | None:
    """Current std of every :class:`DecayingNormalActionNoise` in ``action_noise``, averaged over the noises
    and the action dimensions: ``(in the env's action units, in SB3's scaled space [-1, 1])``; None if none.

    The action units are those of ``action_space`` (the model's): the scaled std times each dimension's
    half-range, the units of ``sigma`` and ``min_sigma`` given with an ``action_space``.
    """
    noises = _decaying_noises(action_noise)
    if not noises or not isinstance(action_space, spaces.Box):
        return None
    half_range = (action_space.high.astype(np.float64) - action_space.low.astype(np.float64)) / 2.0
    in_action_units = float(np.mean([np.mean(noise.sigma * half_range) for noise in noises]))
    scaled = float(np.mean([np.mean(noise.sigma) for noise in noises]))
    return in_action_units, scaled


def record_noise_std(logger: Logger, action_noise: ActionNoise | None, action_space: spaces.Space) -> None:
    """Log :func:`noise_std`: ``train/exploration_std`` in action units, ``train/exploration_std_scaled``."""
    std = noise_std(action_noise, action_space)
    if std is not None:
        logger.record("train/exploration_std", std[0])
        logger.record("train/exploration_std_scaled", std[1])


class NoiseDecayCallback(BaseCallback):
    """Decay a :class:`DecayingNormalActionNoise` with the number of updates of any SB3 off-policy algorithm
    (for example SB3's TD3 and DDPG as the paper's baselines; AD3, UAD3, UDDPG and UTD3 decay it themselves).

    Given ``std``, it is also the exploration noise of Table 1 in a form RL-Zoo passes through (a ``callback:``
    entry of a hyperparameter file, with these keyword arguments): at the start of ``learn``, a model without
    action noise gets ``DecayingNormalActionNoise(std, decay, min_std)``, in ``std_units`` (``action``: the
    env's action units, Table 1's convention; ``scaled``: SB3's [-1, 1]). A model that has a noise keeps it
    (an Optuna trial's, or a resumed model's, whose decay continues from its count of updates).

    :param std: initial standard deviation (Table 1's "Initial variance"), None: make no noise
    :param std_units: ``action`` or ``scaled``, the units of ``std`` and ``min_std``
    :param decay: multiplicative decay per gradient update (Var_dr)
    :param min_std: floor of the standard deviation
    """

    def __init__(
        self,
        std: float | list[float] | None = None,
        std_units: str = "scaled",
        decay: float = 0.9995,
        min_std: float | list[float] = 0.0,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        if std_units not in ("scaled", "action"):
            raise ValueError(f"std_units must be 'scaled' or 'action', got {std_units!r}")
        self.std, self.std_units, self.decay, self.min_std = std, std_units, decay, min_std

    def make_noise(self, action_space: spaces.Space) -> DecayingNormalActionNoise:
        """The noise of ``std`` for ``action_space``."""
        if not isinstance(action_space, spaces.Box):
            raise ValueError(f"exploration noise needs a Box action space, got {action_space}")
        sigma, floor = (np.asarray(value, dtype=np.float64) for value in (self.std, self.min_std))
        if self.std_units == "action":
            return DecayingNormalActionNoise(sigma, self.decay, floor, action_space=action_space)
        shape = action_space.shape
        return DecayingNormalActionNoise(np.broadcast_to(sigma, shape), self.decay, np.broadcast_to(floor, shape))

    def _init_callback(self) -> None:
        if self.std is not None and self.model.action_noise is None:
            noise: ActionNoise = self.make_noise(self.model.action_space)
            if self.model.n_envs > 1:
                noise = VectorizedActionNoise(noise, self.model.n_envs)
            self.model.action_noise = noise
            # a noise made here starts its decay at the model's count of updates; one the model already has
            # (a trial's, a checkpoint's) keeps its own count, so that a resumed run samples what the
            # uninterrupted one would
            set_noise_num_updates(noise, self.model._n_updates)
        bind_noise(self.model.action_noise, self.model.action_space)

    def _on_step(self) -> bool:
        set_noise_num_updates(self.model.action_noise, self.model._n_updates)
        record_noise_std(self.logger, self.model.action_noise, self.model.action_space)
        return True
