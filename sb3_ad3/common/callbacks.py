"""Evaluation callbacks: the paper's evaluation protocol, and overestimation measured rather than assumed.

- :func:`evaluate_parallel` / :class:`ParallelEvalCallback`: ``n`` deterministic test episodes run side by
  side in one ``DummyVecEnv`` with one batched ``predict`` per step (the paper: every 500 updates, 100 test
  episodes of at most Table 1's Runout steps, undiscounted returns).
- :func:`measure_overestimation` / :class:`OverestimationCallback`: the value estimate the paper plots
  (Fig. 7: the mean of Q at the current policy's action over up to 10,000 states) AND the true discounted
  return of the current policy from those same states, by Monte-Carlo rollouts through the env's batched
  model (:func:`sb3_ad3.envs.get_batched_model`). ``bias = estimate - true return``.

Both count their frequency in gradient updates (``model._n_updates``), not in callback calls, so the same
``eval_freq`` means the same thing for replay-buffer algorithms (one call per env step) and for UAD3/UDDPG
(one call per iteration of ``n_samples`` transitions).

Which states: from the replay buffer (uniformly over what it holds) for replay-buffer algorithms, IID
states of the batched model for the unbiased ones (UAD3, UDDPG: no buffer), as the paper does.

Which "estimate": the value the algorithm's actor ascends. An algorithm says what that is by defining
``value_estimates(obs, actions) -> dict`` (an ``estimate`` per state, and any extra per-state values):
AD3/UAD3 give the combination ``(1 - lambda(s)) Q1 + lambda(s) Q2`` with the online weight head (eq. 9)
and ``lambda``. Others are told apart by their structure: TQC (a critic that returns quantiles): the mean
of all quantiles of all critics; SB3's SAC: ``min`` over its critics; otherwise (TD3, DDPG, their
unbiased versions) ``Q1``, as SB3's actors ascend ``q1_forward``. Every critic,
their min and their mean are recorded too (``q1``, ``q2``, ..., ``q_min``, ``q_mean``), and for AD3/UAD3
``lambda_mean``. The true return is computed with the algorithm's own ``gamma``, over a horizon of ``H``
steps with ``gamma**H < horizon_tol`` (default 1e-3) or until termination; the training episode's time
limit is ignored (SB3 bootstraps through time-outs, so Q estimates the infinite-horizon value).
"""

from __future__ import annotations

import copy
import inspect
import math
from collections.abc import Callable, Sequence
from typing import Any, cast

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from sb3_ad3.common.checkpoint import set_vec_env_random_state, vec_env_random_state
from sb3_ad3.common.virtual_agents import VirtualAgentBatch, VirtualAgentsMixin
from sb3_ad3.envs.batched import BatchedModel, get_batched_model

__all__ = [
    "EveryUpdates",
    "OverestimationCallback",
    "ParallelEvalCallback",
    "evaluate_parallel",
    "iid_observations",
    "make_parallel_eval_env",
    "measure_overestimation",
    "monte_carlo_returns",
    "q_estimates",
]


# --------------------------------------------------------------------------------------------------
# Returns: many test episodes in parallel
# --------------------------------------------------------------------------------------------------


def make_parallel_eval_env(env_fn: Callable[[], gym.Env], n_episodes: int) -> DummyVecEnv:
    """``DummyVecEnv`` of ``n_episodes`` copies of ``env_fn()`` (e.g. ``lambda: make_eval_env(env_id)``)."""
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    return DummyVecEnv([env_fn] * n_episodes)


def evaluate_parallel(
    model: BaseAlgorithm,
    vec_env: VecEnv,
    seed: int | None = None,
    info_keys: Sequence[str] = (),
    deterministic: bool = True,
    record_observations: bool = False,
) -> dict[str, Any]:
    """One test episode in each env of ``vec_env``, all at once, with one ``predict`` per step: SB3's
    ``evaluate_policy`` on the VecEnv, with what the paper's protocol reads besides the returns.

    Returns ``returns`` (undiscounted, one per episode), ``lengths``, ``return_mean``, ``return_std``,
    ``length_mean``, ``terminated`` (one flag per episode: it ended by the task's own termination, not by the
    time limit; on continuous MountainCar, the car reached the flag) and its mean ``terminated_fraction``,
    and for every key of ``info_keys`` the mean of that key in the final step's ``info`` (e.g.
    ``distance``, ``average_velocity`` of the cartpole) as ``info_<key>``. Envs that finish early
    keep being stepped (``DummyVecEnv`` resets them) but their later rewards are ignored.
    With ``record_observations``, ``observations`` holds every observation the policy acted on in
    the episodes (raw, before any normalisation; one row per step of a running episode).
    """
    n = vec_env.num_envs
    if seed is not None:
        vec_env.seed(seed)
    terminated = np.zeros(n, dtype=bool)
    finals: dict[str, np.ndarray] = {key: np.full(n, np.nan) for key in info_keys}
    visited: list[np.ndarray] = []
    ended: list[int] = []  # the env of each episode, in the order the episodes ended

    def each_env_step(local: dict[str, Any], _: dict[str, Any]) -> None:
        """SB3's evaluate_policy calls this for each env of a running episode, after each step."""
        i = local["i"]
        if record_observations:
            visited.append(np.array(local["observations"][i], dtype=np.float32))  # the observation acted on
        if local["done"]:
            ended.append(i)
            # SB3's VecEnvs mark a time-limit end (truncated and not terminated) in the info
            terminated[i] = not local["info"].get("TimeLimit.truncated", False)
            for key in info_keys:
                if key in local["info"]:
                    finals[key][i] = float(local["info"][key])

    # one episode in each env (SB3 spreads n episodes over n envs one each)
    episode_returns, episode_lengths = evaluate_policy(
        _NormalizedPolicy(model),
        vec_env,
        n_eval_episodes=n,
        deterministic=deterministic,
        return_episode_rewards=True,
        warn=False,
        callback=each_env_step,
    )
    by_env = np.argsort(ended)  # SB3 lists the episodes in the order they ended: here one per env, in env order
    returns = np.asarray(episode_returns, dtype=np.float64)[by_env]
    lengths = np.asarray(episode_lengths, dtype=np.int64)[by_env]
    result: dict[str, Any] = {
        "returns": returns,
        "lengths": lengths,
        "return_mean": float(returns.mean()),
        "return_std": float(returns.std()),
        "length_mean": float(lengths.mean()),
        "terminated": terminated,
        "terminated_fraction": float(terminated.mean()),
    }
    if record_observations:
        result["observations"] = np.stack(visited)
    for key, values in finals.items():
        result[f"info_{key}"] = float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")
    return result


class _NormalizedPolicy:
    """``model.predict`` on observations normalised as the model's training env normalises them (as SB3's
    EvalCallback sees them: the training env's ``VecNormalize`` statistics, if any)."""

    def __init__(self, model: BaseAlgorithm):
        self.model = model

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False
    ) -> Any:
        return self.model.predict(
            _normalize(self.model, observation), deterministic=deterministic
        )  # no recurrent state


# --------------------------------------------------------------------------------------------------
# Overestimation: value estimate against the Monte-Carlo return of the same states
# --------------------------------------------------------------------------------------------------


def _normalize(model: BaseAlgorithm, obs: np.ndarray) -> np.ndarray:
    vec_normalize = model.get_vec_normalize_env()
    return vec_normalize.normalize_obs(obs) if vec_normalize is not None else obs  # type: ignore[return-value]


def _policy_actions(model: BaseAlgorithm, obs: np.ndarray) -> th.Tensor:
    """Deterministic actions of the current policy, in the policy's scaled space [-1, 1] (a tensor)."""
    obs_tensor = th.as_tensor(_normalize(model, obs), device=model.device)
    with th.no_grad():
        return model.policy._predict(obs_tensor, deterministic=True)


def _env_actions(model: BaseAlgorithm, scaled: th.Tensor) -> np.ndarray:
    """What ``predict`` hands the env: unscaled to the action space's units and clipped to it."""
    space = cast(gym.spaces.Box, model.action_space)  # the continuous-action algorithms this module measures
    actions = model.policy.unscale_action(scaled.cpu().numpy())
    return np.clip(actions, space.low, space.high)


def q_estimates(model: BaseAlgorithm, obs: np.ndarray, batch_size: int = 10_000) -> dict[str, np.ndarray]:
    """Per-state value estimates at the current policy's deterministic action.

    Keys: ``estimate`` (what the actor ascends, see the module docstring), ``q1`` .. ``qK`` (each critic;
    for TQC the mean of its quantiles), ``q_min``, ``q_mean``, and the extra values of the model's
    ``value_estimates`` (``lambda`` for AD3/UAD3).
    """
    value_estimates = getattr(model, "value_estimates", None)
    chunks: dict[str, list[np.ndarray]] = {}
    for start in range(0, len(obs), batch_size):
        part = obs[start : start + batch_size]
        obs_tensor = th.as_tensor(_normalize(model, part), device=model.device)
        with th.no_grad():
            actions = model.policy._predict(obs_tensor, deterministic=True)
            values = model.critic(obs_tensor, actions)  # type: ignore[attr-defined]
            if isinstance(values, th.Tensor) and values.dim() == 3:  # TQC: (batch, critics, quantiles)
                per_critic = values.mean(dim=2)
                estimate = values.flatten(1).mean(dim=1)
            else:
                per_critic = th.cat([q.reshape(-1, 1) for q in values], dim=1)
                estimate = None
            out = {f"q{i + 1}": per_critic[:, i] for i in range(per_critic.shape[1])}
            out["q_min"] = per_critic.min(dim=1).values
            out["q_mean"] = per_critic.mean(dim=1)
            if value_estimates is not None:  # the algorithm says what its actor ascends
                out.update(value_estimates(obs_tensor, actions))
            else:
                if estimate is None:
                    # SAC's actor ascends the min of its critics; TD3's and DDPG's ascend Q1
                    estimate = out["q_min"] if isinstance(model, SAC) else per_critic[:, 0]
                out["estimate"] = estimate
        for key, value in out.items():
            chunks.setdefault(key, []).append(value.cpu().numpy().astype(np.float64))
    return {key: np.concatenate(parts) for key, parts in chunks.items()}


def discount_horizon(gamma: float, horizon_tol: float = 1e-3, max_horizon: int = 10_000) -> int:
    """Smallest ``H`` with ``gamma**H < horizon_tol`` (``max_horizon`` for ``gamma`` of 1)."""
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
    if not 0.0 < horizon_tol < 1.0:
        raise ValueError(f"horizon_tol must lie in (0, 1), got {horizon_tol}")
    if gamma == 0.0:
        return 1
    if gamma == 1.0:
        return max_horizon
    return min(max_horizon, math.floor(math.log(horizon_tol) / math.log(gamma)) + 1)


def monte_carlo_returns(
    model: BaseAlgorithm,
    batched: BatchedModel,
    states: np.ndarray,
    rng: np.random.Generator,
    gamma: float | None = None,
    horizon_tol: float = 1e-3,
    max_horizon: int = 10_000,
) -> np.ndarray:
    """Discounted return of the current deterministic policy from each of ``states`` (one rollout each,
    all in one batch through ``batched.step``), ``gamma`` the model's unless given."""
    gamma = float(model.gamma if gamma is None else gamma)  # type: ignore[attr-defined]  # in SB3's subclasses only
    horizon = discount_horizon(gamma, horizon_tol, max_horizon)
    takes_rng = "rng" in inspect.signature(batched.step).parameters
    step_kwargs = {"rng": rng} if takes_rng else {}
    states = np.array(states, dtype=np.float64, copy=True)
    returns = np.zeros(len(states), dtype=np.float64)
    alive = np.ones(len(states), dtype=bool)
    discount = 1.0
    for _ in range(horizon):
        actions = _env_actions(model, _policy_actions(model, batched.observe(states)))
        states, _, rewards, terminated = batched.step(states, actions, **step_kwargs)
        returns += np.where(alive, discount * np.asarray(rewards, dtype=np.float64), 0.0)
        alive &= ~np.asarray(terminated, dtype=bool)
        discount *= gamma
        if not alive.any():
            break
    return returns


def iid_observations(batched: BatchedModel, n_states: int, seed: int, update: int) -> np.ndarray:
    """``n_states`` IID observations of the batched model, a function of ``(seed, update)`` alone.

    Every algorithm measured with the same ``seed`` at the same ``update`` gets the very same states,
    whatever its own data source (replay buffer or virtual agents): a common ground for comparing
    the overestimation of the two families.
    """
    if n_states < 1:
        raise ValueError(f"n_states must be >= 1, got {n_states}")
    return batched.sample_observations(int(n_states), np.random.default_rng([int(seed), int(update)]))


def _uses_virtual_agents(model: BaseAlgorithm) -> bool:
    return isinstance(model, VirtualAgentsMixin) or isinstance(getattr(model, "replay_buffer", None), VirtualAgentBatch)


def sample_states(
    model: BaseAlgorithm, batched: BatchedModel, n_states: int, rng: np.random.Generator, source: str = "auto"
) -> tuple[np.ndarray, str]:
    """Up to ``n_states`` observations to measure on, and where they came from (``buffer`` or ``model``).

    ``source``: ``buffer`` (uniformly, without replacement, from what the replay buffer holds), ``model``
    (IID states of the batched model) or ``auto`` (``model`` for UAD3/UDDPG and for an empty buffer,
    else ``buffer``).
    """
    if source not in ("auto", "buffer", "model"):
        raise ValueError(f"source must be 'auto', 'buffer' or 'model', got {source!r}")
    buffer = getattr(model, "replay_buffer", None)
    if source == "auto":
        source = "model" if _uses_virtual_agents(model) or buffer is None or buffer.size() == 0 else "buffer"
    if source == "model":
        return batched.observe(batched.sample_states(n_states, rng)), "model"
    if buffer is None or _uses_virtual_agents(model):
        raise ValueError(f"{type(model).__name__} has no replay buffer to sample states from: use source='model'")
    if isinstance(buffer.observations, dict):
        raise ValueError("dict observations are not supported")
    held = buffer.size() * buffer.n_envs
    if held == 0:
        raise ValueError("the replay buffer is empty")
    flat = buffer.observations[: buffer.size()].reshape(held, -1)
    index = rng.choice(held, size=min(n_states, held), replace=False)
    return flat[index].astype(np.float32), "buffer"


#: the quantiles of lambda(s) over the value states that :func:`measure_overestimation` reports
LAMBDA_QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
LAMBDA_FIELDS = (
    *(f"lambda_q{round(100 * q):02d}" for q in LAMBDA_QUANTILES),
    "lambda_below_0_1",
    "lambda_above_0_9",
)


def measure_overestimation(
    model: BaseAlgorithm,
    batched: BatchedModel,
    n_states: int = 10_000,
    rng: np.random.Generator | None = None,
    source: str = "auto",
    horizon_tol: float = 1e-3,
    max_horizon: int = 10_000,
    observations: np.ndarray | None = None,
    truth: bool = True,
) -> dict[str, float]:
    """Mean value estimates and mean Monte-Carlo return over the same states, and their differences.

    With ``truth=False`` the Monte-Carlo rollouts are skipped (the costly part): the estimates alone, with
    ``true_return``, ``bias`` and ``bias_min`` NaN.

    The states: ``observations`` if given (up to ``n_states`` of them, drawn uniformly without
    replacement when there are more), else those of :func:`sample_states` with ``source``.
    Keys: ``estimate``, ``true_return``, ``bias`` (= estimate - true_return), ``q1``..., ``q_min``,
    ``q_mean``, ``bias_min`` (= q_min - true_return), ``n_states``; for AD3/UAD3 also ``lambda_mean``, the
    quantiles ``lambda_q05`` ... ``lambda_q95`` of :data:`LAMBDA_QUANTILES`, and the shares of states with
    lambda(s) below 0.1 (``lambda_below_0_1``) and above 0.9 (``lambda_above_0_9``).
    """
    rng = np.random.default_rng() if rng is None else rng
    if observations is None:
        obs, _ = sample_states(model, batched, n_states, rng, source)
    else:
        obs = np.asarray(observations, dtype=np.float32)
        if obs.ndim != 2 or len(obs) == 0:
            raise ValueError(f"observations must be a non-empty (n, obs_dim) array, got shape {obs.shape}")
        if len(obs) > n_states:
            obs = obs[np.sort(rng.choice(len(obs), size=n_states, replace=False))]
    estimates = q_estimates(model, obs)
    result: dict[str, float] = {key: float(value.mean()) for key, value in estimates.items() if key != "lambda"}
    if "lambda" in estimates:
        # lambda(s)'s distribution over the states, not its mean alone: the two critics are exchangeable, so a
        # mean near 0.5 can hide a weight that picks one critic (near 0 or 1) state by state
        weight = np.asarray(estimates["lambda"], dtype=float).ravel()
        result["lambda_mean"] = float(weight.mean())
        for q in LAMBDA_QUANTILES:
            result[f"lambda_q{round(100 * q):02d}"] = float(np.quantile(weight, q))
        result["lambda_below_0_1"] = float((weight < 0.1).mean())
        result["lambda_above_0_9"] = float((weight > 0.9).mean())
    if truth:
        true = monte_carlo_returns(
            model,
            batched,
            batched.states_from_observations(obs),
            rng,
            horizon_tol=horizon_tol,
            max_horizon=max_horizon,
        )
        result["true_return"] = float(true.mean())
    else:
        result["true_return"] = float("nan")
    result["bias"] = result["estimate"] - result["true_return"]
    result["bias_min"] = result["q_min"] - result["true_return"]
    result["n_states"] = float(len(obs))
    return result


# --------------------------------------------------------------------------------------------------
# Callbacks
# --------------------------------------------------------------------------------------------------


class EveryUpdates(BaseCallback):
    """Runs :meth:`_evaluate` each time ``model._n_updates`` reaches the next multiple of ``eval_freq``
    (and once more at the end of training if the last update reached one that no callback call saw)."""

    def __init__(self, eval_freq: int, verbose: int = 0):
        super().__init__(verbose)
        if eval_freq < 1:
            raise ValueError(f"eval_freq (in gradient updates) must be >= 1, got {eval_freq}")
        self.eval_freq = int(eval_freq)
        self._next = self.eval_freq
        self._restored = False

    def _init_callback(self) -> None:
        if self._restored:  # a checkpoint's schedule: its next evaluation may be due at this very update
            self._restored = False
            return
        done = int(getattr(self.model, "_n_updates", 0))
        self._next = (done // self.eval_freq + 1) * self.eval_freq

    def state_dict(self) -> dict[str, Any]:
        """The schedule (next evaluation, call count), for :mod:`sb3_ad3.common.checkpoint`."""
        return {"next": self._next, "n_calls": self.n_calls}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue the schedule of :meth:`state_dict` (kept by the next ``init_callback``)."""
        self._next = int(state["next"])
        self.n_calls = int(state["n_calls"])
        self._restored = True

    def _on_step(self) -> bool:
        updates = int(getattr(self.model, "_n_updates", 0))
        if updates >= self._next:
            self._next = (updates // self.eval_freq + 1) * self.eval_freq
            self._evaluate(updates)
        return True

    def _on_training_end(self) -> None:
        # replay-buffer algorithms end with an update that no later callback call sees
        updates = int(getattr(self.model, "_n_updates", 0))
        if updates >= self._next:
            self._next = (updates // self.eval_freq + 1) * self.eval_freq
            self._evaluate(updates)

    def _evaluate(self, updates: int) -> None:
        raise NotImplementedError


class OverestimationCallback(EveryUpdates):
    """Every ``eval_freq`` gradient updates: the value estimate of the current policy (Fig. 7) and its
    true discounted return from the same states, by Monte-Carlo rollouts through the batched model.

    Logged under ``bias/`` (``bias/estimate``, ``bias/true_return``, ``bias/bias``, ``bias/q_min``,
    ``bias/bias_min``, ``bias/q1``, ...), and appended to :attr:`history` as dicts with ``update`` and
    ``timesteps``. Works with any SB3 off-policy algorithm (TD3, DDPG, SAC, sb3-contrib's TQC, AD3, UAD3,
    UDDPG) on an env with a batched model; stochastic policies are measured at their deterministic action.

    :param eval_env_or_model: an env (gymnasium or VecEnv) with a batched model, or a
        :class:`~sb3_ad3.envs.BatchedModel`; ``None`` uses the training env
    :param eval_freq: in gradient updates (the paper: 500)
    :param n_states: states per measurement (the paper: 10,000)
    :param source: ``auto``, ``buffer`` or ``model`` (see :func:`sample_states`)
    :param horizon_tol: rollouts stop when ``gamma**t < horizon_tol`` (or every state terminated)
    :param max_horizon: cap on the rollout length (for ``gamma`` = 1)
    :param seed: seed of the state sampling and of random dynamics
    :param truth_every: the Monte-Carlo truth at the measurements whose update is a multiple of this (a multiple
        of ``eval_freq``); the others give the estimates alone, ``true_return`` and ``bias`` NaN. ``None``: at
        every measurement
    """

    def __init__(
        self,
        eval_env_or_model: gym.Env | VecEnv | BatchedModel | None = None,
        eval_freq: int = 500,
        n_states: int = 10_000,
        source: str = "auto",
        horizon_tol: float = 1e-3,
        max_horizon: int = 10_000,
        seed: int | None = None,
        verbose: int = 0,
        truth_every: int | None = None,
    ):
        super().__init__(eval_freq, verbose)
        if truth_every is not None and (truth_every < 1 or truth_every % self.eval_freq):
            raise ValueError(f"truth_every must be a positive multiple of eval_freq ({eval_freq}), got {truth_every}")
        self.truth_every = truth_every
        self._target = eval_env_or_model
        self.batched: BatchedModel | None = eval_env_or_model if isinstance(eval_env_or_model, BatchedModel) else None
        self.n_states = int(n_states)
        self.source = source
        self.horizon_tol = horizon_tol
        self.max_horizon = max_horizon
        self.rng = np.random.default_rng(seed)
        self.history: list[dict[str, float]] = []

    def _init_callback(self) -> None:
        super()._init_callback()
        if self.batched is None:
            target = self._target if self._target is not None else self.model.get_env()
            self.batched = get_batched_model(target)

    def state_dict(self) -> dict[str, Any]:
        """Schedule, history and the generator of the states and random dynamics, at their position."""
        return {**super().state_dict(), "history": copy.deepcopy(self.history), "rng": copy.deepcopy(self.rng)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.history = copy.deepcopy(state["history"])
        self.rng = copy.deepcopy(state["rng"])

    def measure(self, truth: bool = True) -> dict[str, float]:
        """One measurement now (also usable outside ``learn``, after :meth:`init_callback`); ``truth=False``:
        the estimates alone."""
        assert self.batched is not None
        return measure_overestimation(
            self.model,
            self.batched,
            self.n_states,
            self.rng,
            self.source,
            self.horizon_tol,
            self.max_horizon,
            truth=truth,
        )

    def truth_due(self, updates: int) -> bool:
        """Whether the measurement at ``updates`` includes the Monte-Carlo truth (``truth_every``)."""
        return self.truth_every is None or updates % self.truth_every == 0

    def _evaluate(self, updates: int) -> None:
        result = self.measure(truth=self.truth_due(updates))
        for key, value in result.items():
            self.logger.record(f"bias/{key}", value)
        self.history.append({"update": float(updates), "timesteps": float(self.num_timesteps), **result})
        if self.verbose >= 1:
            print(
                f"updates={updates} estimate={result['estimate']:.3f} true_return={result['true_return']:.3f} "
                f"bias={result['bias']:.3f}"
            )


class ParallelEvalCallback(EveryUpdates):
    """Every ``eval_freq`` gradient updates, ``n_eval_episodes`` deterministic test episodes side by side
    (:func:`evaluate_parallel`). Logged under ``eval/`` and appended to :attr:`history`.

    :param env_fn: builds one evaluation env, e.g. ``lambda: make_eval_env("Pendulum-v1")`` (episodes of at
        most Table 1's Runout steps)
    :param eval_freq: in gradient updates (the paper: 500)
    :param n_eval_episodes: the paper: 100
    :param info_keys: keys of the final step's ``info`` to average (e.g. ``("distance", "average_velocity")``)
    :param seed: evaluation ``k`` resets the envs with seed ``seed + k`` (``None``: unseeded)
    :param record_observations: keep the observations of the latest evaluation's episodes in
        :attr:`last_observations` (e.g. to measure the bias on the states the greedy policy visits)
    """

    def __init__(
        self,
        env_fn: Callable[[], gym.Env],
        eval_freq: int = 500,
        n_eval_episodes: int = 100,
        info_keys: Sequence[str] = (),
        seed: int | None = None,
        record_observations: bool = False,
        verbose: int = 0,
    ):
        super().__init__(eval_freq, verbose)
        self.vec_env = make_parallel_eval_env(env_fn, n_eval_episodes)
        self.info_keys = tuple(info_keys)
        self.seed = seed
        self.record_observations = bool(record_observations)
        #: with ``record_observations``: the observations the greedy policy met in the latest evaluation
        self.last_observations: np.ndarray | None = None
        self.history: list[dict[str, float]] = []

    def state_dict(self) -> dict[str, Any]:
        """Schedule, history, and each test env's generator (unseeded evaluations continue its stream)."""
        return {
            **super().state_dict(),
            "history": copy.deepcopy(self.history),
            "eval_env": vec_env_random_state(self.vec_env),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        set_vec_env_random_state(self.vec_env, state["eval_env"])
        super().load_state_dict(state)
        self.history = copy.deepcopy(state["history"])

    def _evaluate(self, updates: int) -> None:
        seed = None if self.seed is None else self.seed + len(self.history)
        result = evaluate_parallel(
            self.model, self.vec_env, seed=seed, info_keys=self.info_keys, record_observations=self.record_observations
        )
        self.last_observations = result.get("observations")
        self.logger.record("eval/mean_reward", result["return_mean"])
        self.logger.record("eval/std_reward", result["return_std"])
        row = {key: value for key, value in result.items() if not isinstance(value, np.ndarray)}
        self.history.append({"update": float(updates), "timesteps": float(self.num_timesteps), **row})
        if self.verbose >= 1:
            print(f"updates={updates} return={result['return_mean']:.2f} +/- {result['return_std']:.2f}")
