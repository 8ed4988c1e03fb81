"""The unbiased data source of Algorithm 2: IID "parallel virtual agents" instead of a replay buffer.

Each iteration samples N states IID over the task's state space (the env's batched model),
chooses their actions with the current actor plus exploration noise, takes ONE step from every
state at once, and hands exactly those N transitions to one update of the host algorithm
(AD3 for UAD3, DDPG for UDDPG, TD3 for UTD3). The update code is the host's own; only where the
minibatch comes from changes.

The batched model is the env's as given (:func:`sb3_ad3.envs.get_batched_model`): its action and reward
wrappers are composed with the unwrapped env's model, so a virtual agent's action goes through the same
transformations as an action handed to the env, and its reward through the same as the env's rewards;
wrappers that cannot be composed are refused by name.

Counting: one iteration is N transitions, like one step of a VecEnv with N envs. So
``num_timesteps`` grows by N per iteration, callbacks (``EvalCallback``'s ``eval_freq`` included)
are called once per iteration, and ``train/n_updates`` counts iterations.
"""

from __future__ import annotations

import inspect
from typing import Any, ClassVar, cast

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import BaseBuffer, ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ProgressBarCallback
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise, VectorizedActionNoise
from stable_baselines3.common.type_aliases import MaybeCallback, ReplayBufferSamples, RolloutReturn, TrainFreq
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sb3_ad3.common.checks import check_family, check_hyperparameters, continuous_action_env, warn_user
from sb3_ad3.common.noise import DecayingNormalActionNoise, record_noise_std, set_noise_num_updates
from sb3_ad3.envs.batched import BatchedModel, NoBatchedModelError, get_batched_model

#: the host keywords the mixin checks (``check_hyperparameters``) before the host is built
_CHECKED = ("tau", "gamma", "weight_learning_rate", "policy_delay", "target_policy_noise", "target_noise_clip")


def check_n_samples(n_samples: Any) -> None:
    if isinstance(n_samples, bool) or not (isinstance(n_samples, (int, np.integer)) and n_samples >= 1):
        raise ValueError(
            f"n_samples (Table 1 'Sample', the number of virtual agents) must be an integer >= 1, got {n_samples!r}"
        )


class VirtualAgentBatch(BaseBuffer):
    """Holds the N transitions of the current iteration where the host algorithm expects its
    replay buffer. ``sample`` hands them out once: one update per sampled batch (Algorithm 2)."""

    #: a model's buffer class says its data source (:func:`sb3_ad3.common.checks.check_family`)
    holds_virtual_agents: ClassVar[bool] = True

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        **_: Any,
    ):
        super().__init__(buffer_size, observation_space, action_space, device=device, n_envs=n_envs)
        self.batch: ReplayBufferSamples | None = None
        self.consumed = True

    def set(self, batch: ReplayBufferSamples) -> None:
        self.batch, self.consumed = batch, False
        self.pos = self.buffer_size
        self.full = True

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:
        if self.batch is None or self.consumed:
            raise RuntimeError(
                "the virtual-agent batch of this iteration was already used: the unbiased algorithms do exactly "
                "one update per sampled batch (gradient_steps=1)"
            )
        self.consumed = True
        return self.batch

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> ReplayBufferSamples:
        raise NotImplementedError("VirtualAgentBatch stores no past transitions")


def _gaussian_parameters(noise: ActionNoise | None) -> tuple[np.ndarray, np.ndarray] | None:
    """(mean, std) of a Gaussian action noise, for drawing all N agents' noise in one call."""
    if isinstance(noise, VectorizedActionNoise):
        noise = noise.noises[0]
    if isinstance(noise, DecayingNormalActionNoise):
        return noise._mean, noise.sigma
    if isinstance(noise, NormalActionNoise):
        return noise._mu, noise._sigma
    return None


class _VirtualAgentsProgressBar(ProgressBarCallback):
    """SB3's progress bar, advancing by the N transitions of an iteration."""

    def _on_step(self) -> bool:
        self.pbar.update(self.model.n_samples)  # type: ignore[attr-defined]
        return True


class VirtualAgentsMixin:
    """Turns an SB3 off-policy algorithm into its unbiased version (Algorithm 2).

    Put it first in the bases: ``class UAD3(VirtualAgentsMixin, AD3)``. The host algorithm is
    built with ``replay_buffer_class=VirtualAgentBatch``, ``buffer_size = batch_size = n_samples``,
    ``learning_starts=0``, ``train_freq=1``, ``gradient_steps=1``.
    """

    n_samples: int
    _batched_model: BatchedModel | None
    _virtual_rng: np.random.Generator

    def __init__(
        self,
        policy: Any,
        env: Any,
        learning_rate: Any = 1e-3,
        *,
        n_samples: int = 200,
        _init_setup_model: bool = True,
        **host_kwargs: Any,
    ) -> None:
        """The host's constructor on the virtual agents' data source: ``buffer_size = batch_size = n_samples``
        and :data:`VIRTUAL_AGENT_SETTINGS`, then the virtual agents, then the model. ``host_kwargs`` are the
        host's own keywords (tau, gamma, action_noise, ...); they are checked here, whatever the host."""
        check_n_samples(n_samples)
        check_hyperparameters(learning_rate=learning_rate, **{k: host_kwargs[k] for k in _CHECKED if k in host_kwargs})
        if isinstance(learning_rate, (int, float)) and learning_rate >= 1:
            # n_samples used to be the third positional parameter; the slot is TD3's learning_rate now
            warn_user(
                f"learning_rate={learning_rate!r} is the third positional parameter, as in TD3; if it was meant "
                f"as the number of virtual agents, pass it by keyword: {type(self).__name__}(policy, env, "
                f"n_samples={learning_rate!r})"
            )
        env = continuous_action_env(type(self).__name__, env, host_kwargs.get("verbose", 0))
        super().__init__(  # type: ignore[call-arg]
            policy,
            env,
            learning_rate,
            buffer_size=int(n_samples),
            batch_size=int(n_samples),
            _init_setup_model=False,
            **VIRTUAL_AGENT_SETTINGS,
            **host_kwargs,
        )
        self._setup_virtual_agents(n_samples)
        if _init_setup_model:
            self._setup_model()

    def _setup_virtual_agents(self, n_samples: int) -> None:
        check_n_samples(n_samples)
        self.n_samples = int(n_samples)
        #: the class that built the model, saved with it and checked when a file is loaded
        self.algorithm_name = type(self).__name__
        self._batched_model = None
        self._virtual_rng = np.random.default_rng(self.seed)  # type: ignore[attr-defined]
        if self.env is not None:  # type: ignore[attr-defined]
            self._find_batched_model()

    def _find_batched_model(self) -> BatchedModel:
        env = self.env  # type: ignore[attr-defined]
        try:
            # the model composes the env's action and reward wrappers (RescaleAction, TransformReward, ...)
            # and refuses those it cannot, so the virtual agents step as the env itself would
            model = get_batched_model(env)
        except NoBatchedModelError as error:
            raise type(error)(f"{type(self).__name__} cannot sample IID virtual agents: {error}") from error
        vec_normalize = self._vec_normalize_env  # type: ignore[attr-defined]
        if vec_normalize is not None and vec_normalize.norm_reward and vec_normalize.training:
            raise ValueError(
                f"{type(self).__name__} cannot use VecNormalize(norm_reward=True) while it learns its statistics: "
                "reward normalisation follows the discounted return along episodes, and IID virtual agents have "
                "none (use norm_reward=False, or freeze the statistics with training=False to scale the rewards "
                "by them)"
            )
        obs_space = self.observation_space  # type: ignore[attr-defined]
        if not isinstance(obs_space, spaces.Box) or obs_space.shape != model.observation_space.shape:
            raise ValueError(
                f"{type(self).__name__} needs the env's observations to be those of its batched model "
                f"({model.observation_space}); got {obs_space} (observation wrappers are not supported)"
            )
        self._batched_model = model
        self._model_takes_rng = "rng" in inspect.signature(model.step).parameters
        return model

    def _setup_model(self) -> None:
        check_family(self, trained_on_virtual_agents=True)  # a file being loaded is of this family
        super()._setup_model()  # type: ignore[misc]

    def _init_callback(self, callback: Any, progress_bar: bool = False) -> BaseCallback:
        callback = super()._init_callback(callback, progress_bar=False)  # type: ignore[misc]
        if progress_bar:
            callback = CallbackList([callback, _VirtualAgentsProgressBar()])
            callback.init_callback(self)
        return callback

    def set_env(self, env: Any, force_reset: bool = True) -> None:
        super().set_env(env, force_reset)  # type: ignore[misc]
        self._find_batched_model()

    def sample_transitions(self) -> ReplayBufferSamples:
        """Algorithm 2, lines 4-6: N IID states, actions of the current actor plus noise, one step each."""
        model = self._batched_model or self._find_batched_model()
        rng = self._virtual_rng
        n = self.n_samples
        vec_normalize: VecNormalize | None = self._vec_normalize_env  # type: ignore[attr-defined]
        states = model.sample_states(n, rng)
        obs = model.observe(states)
        if vec_normalize is not None and vec_normalize.training and vec_normalize.norm_obs:
            # The env is never stepped: the observation statistics learn from the virtual agents
            vec_normalize.obs_rms.update(obs)
        policy_obs = vec_normalize.normalize_obs(obs) if vec_normalize is not None else obs
        device = self.device  # type: ignore[attr-defined]
        obs_tensor = th.as_tensor(policy_obs, device=device)
        with th.no_grad():
            scaled_actions = self.policy._predict(obs_tensor, deterministic=True).cpu().numpy()  # type: ignore[attr-defined]
        gaussian = _gaussian_parameters(self.action_noise)  # type: ignore[attr-defined]
        if gaussian is not None:
            mean, std = gaussian
            scaled_actions = scaled_actions + rng.normal(mean, std, size=scaled_actions.shape)
        elif self.action_noise is not None:  # type: ignore[attr-defined]
            scaled_actions = scaled_actions + np.stack([self.action_noise() for _ in range(n)])  # type: ignore[attr-defined]
        scaled_actions = np.clip(scaled_actions, -1.0, 1.0).astype(np.float32)
        env_actions = self.policy.unscale_action(scaled_actions)  # type: ignore[attr-defined]
        # Models with random dynamics (the robot arm's moving goal) draw from the seeded stream too
        step_kwargs = {"rng": rng} if self._model_takes_rng else {}
        _, next_obs, rewards, terminated = model.step(states, env_actions, **step_kwargs)
        if vec_normalize is not None and vec_normalize.norm_reward:
            if vec_normalize.training:
                raise ValueError(
                    f"{type(self).__name__}: VecNormalize(norm_reward=True) started learning its statistics "
                    "(training=True), which IID virtual agents cannot feed: set training=False"
                )
            rewards = vec_normalize.normalize_reward(rewards)  # frozen: a fixed scale, as SB3's replay buffers
        rewards = rewards.astype(np.float32)
        self._last_virtual_reward = float(rewards.mean())
        if vec_normalize is not None:
            next_obs = cast(np.ndarray, vec_normalize.normalize_obs(next_obs))  # Box observations (checked)
        return ReplayBufferSamples(
            observations=obs_tensor,
            actions=th.as_tensor(scaled_actions, device=device),
            next_observations=th.as_tensor(next_obs, device=device),
            dones=th.as_tensor(terminated.astype(np.float32), device=device).reshape(-1, 1),
            rewards=th.as_tensor(rewards, device=device).reshape(-1, 1),
        )

    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        train_freq: TrainFreq,
        replay_buffer: ReplayBuffer,
        action_noise: ActionNoise | None = None,
        learning_starts: int = 0,
        log_interval: int | None = None,
    ) -> RolloutReturn:
        """One iteration's data instead of env steps; the host's ``learn`` then calls ``train`` once."""
        self.policy.set_training_mode(False)  # type: ignore[attr-defined]
        callback.on_rollout_start()
        # the host was built with replay_buffer_class=VirtualAgentBatch: that is what it hands in
        cast(VirtualAgentBatch, replay_buffer).set(self.sample_transitions())
        self.num_timesteps += self.n_samples  # type: ignore[attr-defined]
        callback.update_locals(locals())
        if not callback.on_step():
            return RolloutReturn(self.n_samples, 0, continue_training=False)
        self._update_current_progress_remaining(self.num_timesteps, self._total_timesteps)  # type: ignore[attr-defined]
        self._on_step()  # type: ignore[attr-defined]
        iteration = self._n_updates + 1  # type: ignore[attr-defined]
        self.logger.record("rollout/virtual_reward_mean", self._last_virtual_reward)  # type: ignore[attr-defined]
        if log_interval is not None and iteration % log_interval == 0:
            self.dump_logs()  # type: ignore[attr-defined]
        callback.on_rollout_end()
        return RolloutReturn(self.n_samples, 0, continue_training=True)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        super().train(gradient_steps, batch_size)  # type: ignore[misc]
        if not getattr(self, "decays_action_noise", False):
            # Var_dr decay per update for hosts that do not decay the noise themselves (DDPG, TD3; AD3 does)
            set_noise_num_updates(self.action_noise, self._n_updates)  # type: ignore[attr-defined]
            record_noise_std(self.logger, self.action_noise, self.action_space)  # type: ignore[attr-defined]

    def save_replay_buffer(self, path: Any) -> None:
        """Refused: the virtual agents keep no replay buffer (each iteration's N transitions are used once)."""
        raise TypeError(
            f"{type(self).__name__} has no replay buffer to save: it learns from IID virtual agents, N new transitions "
            "per iteration, used once (save the model with save())"
        )

    def load_replay_buffer(self, path: Any, truncate_last_traj: bool = True) -> None:
        """Refused: the virtual agents keep no replay buffer."""
        raise TypeError(f"{type(self).__name__} has no replay buffer to load: it learns from IID virtual agents")

    def learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 500,
        tb_log_name: str | None = None,
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> Any:
        """Train until ``total_timesteps`` transitions are counted (``n_samples`` per iteration, one update each:
        ``ceil(total_timesteps / n_samples)`` iterations); logs are written every ``log_interval`` iterations."""
        return super().learn(  # type: ignore[misc]
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name or type(self).__name__,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_batched_model"]  # type: ignore[misc]


# Arguments the unbiased algorithms fix, documented once for all of them.
VIRTUAL_AGENT_SETTINGS = dict(learning_starts=0, train_freq=1, gradient_steps=1, replay_buffer_class=VirtualAgentBatch)
