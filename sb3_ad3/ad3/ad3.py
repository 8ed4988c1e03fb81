import io
import numbers
from pathlib import Path
from typing import Any, ClassVar, Literal, NamedTuple, TypeVar, cast

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy, ContinuousCritic
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, ReplayBufferSamples, Schedule
from stable_baselines3.common.utils import FloatSchedule, get_parameters_by_name, polyak_update, update_learning_rate
from stable_baselines3.td3.policies import Actor
from torch.nn import functional as F

from sb3_ad3.ad3 import ablations
from sb3_ad3.ad3.policies import AD3Policy, CnnPolicy, MlpPolicy, MultiInputPolicy, WeightNetwork
from sb3_ad3.common.checks import (
    NetworkMismatchError,
    check_family,
    check_hyperparameters,
    continuous_action_env,
)
from sb3_ad3.common.noise import bind_noise, record_noise_std, set_noise_num_updates
from sb3_ad3.common.precision import (
    MatmulRouteMixin,
    Precision,
    autocast,
    check_precision,
    fp32_passes,
    resolve_dtype,
)
from sb3_ad3.common.virtual_agents import VirtualAgentsMixin

SelfAD3 = TypeVar("SelfAD3", bound="AD3")

SignRule = Literal["text", "proof"]
SIGN_RULES: tuple[str, ...] = ("text", "proof")
ActorObjective = Literal["adaptive", "fixed", "min"]
ACTOR_OBJECTIVES: tuple[str, ...] = ("adaptive", "fixed", "min")


def sign_of(x: th.Tensor, rule: SignRule) -> th.Tensor:
    """Sign(lambda) of eq. 8 from its argument ``x`` = mean min(Q1, Q2)(s, mu_new(s)) - old combined value.

    - ``"text"``: the definition after eq. 8, I(x) = 1 when x < 0, and -1 otherwise.
    - ``"proof"``: what the proof of Theorem 2 assumes, Sign = 1 when x >= 0, and -1 otherwise.

    In both, lambda minimises J(lambda) = Sign * combined value (eq. 7, eq. 10, Algorithm 1 line 14).
    """
    non_negative = (x >= 0).to(x.dtype)
    if rule == "text":
        return 1.0 - 2.0 * non_negative
    return 2.0 * non_negative - 1.0


def check_actor_objective(actor_objective: str, fixed_weight: float) -> None:
    """Raise a ``ValueError`` naming an unknown ``actor_objective``, or a ``fixed_weight`` outside [0, 1] (or
    given with an objective that does not read it)."""
    if actor_objective not in ACTOR_OBJECTIVES:
        raise ValueError(f"actor_objective must be one of {ACTOR_OBJECTIVES}, got {actor_objective!r}")
    if isinstance(fixed_weight, bool) or not isinstance(fixed_weight, numbers.Real):
        raise ValueError(f"fixed_weight must be a number in [0, 1], got {fixed_weight!r}")
    if not 0.0 <= float(fixed_weight) <= 1.0:
        raise ValueError(f"fixed_weight must lie in [0, 1], got {fixed_weight!r}")
    if actor_objective != "fixed" and fixed_weight != 0.5:
        raise ValueError(
            f'fixed_weight={fixed_weight} is read only with actor_objective="fixed", not {actor_objective!r}'
        )


class AD3Stats(NamedTuple):
    """What one full AD3 iteration reports, as 0-d tensors (no ``.item()`` in the loop)."""

    critic1_loss: th.Tensor
    critic2_loss: th.Tensor
    q1_mean: th.Tensor
    q2_mean: th.Tensor
    actor_loss: th.Tensor
    weight_loss: th.Tensor
    weight_mean: th.Tensor
    weight_std: th.Tensor
    sign_positive: th.Tensor


class AD3(MatmulRouteMixin, OffPolicyAlgorithm):
    """
    Adaptive Delayed Deep Deterministic Policy Gradient (AD3).

    Paper: H. Zhang and W. Huang, "Deep Reinforcement Learning with Adaptive Combined Critics"
    (OpenReview gtwVBChN8td), Algorithm 1.

    Two critics learn independently, each against its own target (eqs. 3, 4). The actor
    maximises their combination (1 - lambda'(s)) Q1 + lambda'(s) Q2 with the target weight head
    lambda' (eq. 6). The weight head lambda(s) then minimises Sign * combined value at the new
    policy (eq. 7), where Sign compares the pessimistic new value with the old combined value
    (eq. 8). All four targets are soft-updated (eq. 10).

    The generic hyperparameters default to SB3's TD3 defaults (learning rate 1e-3, buffer 1e6,
    ``learning_starts`` 100, batch 256, tau 0.005, gamma 0.99, one update per step), so AD3 drops
    in for TD3. What is AD3's own keeps AD3's defaults: the actor every iteration
    (``policy_delay=1``) and no target-policy smoothing (Algorithm 1), the weight head and its
    settings. The paper's values, Table 1's shared ones (learning rates 0.001, tau 0.01, gamma
    0.9, batch 200) and the per-task ones (memory, noise, budgets), are in the shipped RL-Zoo
    files ``hyperparams/ad3.yml``.

    The parameters are TD3's, in TD3's order (a positional argument means what it means to ``TD3``),
    then AD3's own, keyword-only: ``weight_learning_rate``, ``sign_rule``, ``precision``, and the two
    ablations of the adaptive weight, ``actor_objective`` and ``fixed_weight``.

    :param policy: The policy model to use (MlpPolicy, CnnPolicy, MultiInputPolicy)
    :param env: The environment to learn from (if registered in Gym, can be str)
    :param learning_rate: learning rate of the actor and both critics (LR_a, LR_c1, LR_c2), SB3's 1e-3
        (Table 1: 0.001); it can be a function of the current progress remaining (from 1 to 0)
    :param buffer_size: size of the replay buffer, SB3's 1e6 (Table 1 "Memory", per task, in ``hyperparams/ad3.yml``)
    :param learning_starts: how many steps of the model to collect transitions for before
        learning starts, SB3's 100 (Algorithm 1 starts when the buffer is full: ``buffer_size``)
    :param batch_size: Minibatch size for each gradient update, SB3's TD3 default 256 (Table 1 "Batch": 200)
    :param tau: the soft update coefficient of all four targets (eq. 10), in [0, 1], SB3's TD3 default
        0.005 (Table 1: 0.01)
    :param gamma: the discount factor, in [0, 1], SB3's 0.99 (Table 1: 0.9, a horizon of about ten steps)
    :param train_freq: Update the model every ``train_freq`` steps. Alternatively pass a tuple of
        frequency and unit like ``(5, "step")`` or ``(2, "episode")``.
    :param gradient_steps: How many gradient steps to do after each rollout; ``-1`` means as
        many as steps done in the environment during the rollout
    :param action_noise: the action noise; Table 1's exploration is
        :class:`sb3_ad3.DecayingNormalActionNoise`, which AD3 decays after every update
    :param replay_buffer_class: Replay buffer class to use. If ``None``, it will be automatically selected.
    :param replay_buffer_kwargs: Keyword arguments to pass to the replay buffer on creation.
    :param optimize_memory_usage: Enable a memory efficient variant of the replay buffer
    :param n_steps: n-step returns through SB3's ``NStepReplayBuffer`` when > 1 (not in the paper)
    :param policy_delay: the actor, the weight and the targets are updated once every
        ``policy_delay`` critic updates; 1 (every iteration) is Algorithm 1
    :param target_policy_noise: standard deviation of TD3's target smoothing noise; 0 (none) is the paper
    :param target_noise_clip: limit of the absolute value of the target smoothing noise
    :param stats_window_size: Window size for the rollout logging
    :param tensorboard_log: the log location for tensorboard (if None, no logging)
    :param policy_kwargs: additional arguments to be passed to the policy on creation, for example
        ``net_arch``, ``weight_net_arch``, ``weight_type``, ``weight_squash``, ``weight_init``
    :param verbose: Verbosity level: 0 for no output, 1 for info messages, 2 for debug messages
    :param seed: Seed for the pseudo random generators
    :param device: Device (cpu, cuda, ...) on which the code should be run.
    :param _init_setup_model: Whether or not to build the network at the creation of the instance
    :param weight_learning_rate: learning rate of the weight head (LR_lambda); ``None`` uses
        ``learning_rate``
    :param sign_rule: ``"text"`` (default, eq. 8's definition) or ``"proof"`` (Theorem 2's proof);
        see :func:`~sb3_ad3.ad3.ad3.sign_of` and "The sign rule" in ``docs/algorithms.md``
    :param precision: ``"fp32"`` (default) or ``"bf16"``. fp32 runs the update's matrix products on the fastest
        kernel this CPU computes them in fp32 with (checked at run time; see :mod:`sb3_ad3.common.precision`).
        ``"bf16"`` runs the update's network passes under ``torch.autocast`` in bfloat16, except those eq. 8's sign
        is computed from, which stay fp32; master weights, optimizers and targets stay fp32. A device without
        native bf16 warns once and runs fp32. Its effect on learning is measured in ``benchmarks/results/BF16.md``.
    :param actor_objective: what the actor ascends (step 2). ``"adaptive"`` (default) is the paper's eq. 6,
        the combined value with the learned target weight lambda'(s). The other two are ablations, not the
        paper's algorithm: ``"fixed"``, eq. 6 with lambda' = ``fixed_weight`` everywhere; ``"min"``, TD3's
        min(Q1, Q2). In both the weight head is not trained (steps 3 and 4 of the update, eqs. 7 and 8, are
        skipped: nothing reads lambda), and everything else is AD3's: two critics against their own targets,
        the actor every iteration, no target smoothing. See "Ablations of the weight" in ``docs/algorithms.md``.
    :param fixed_weight: lambda of ``actor_objective="fixed"``, in [0, 1]; 0.5 ascends the mean of the critics
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": MlpPolicy,
        "CnnPolicy": CnnPolicy,
        "MultiInputPolicy": MultiInputPolicy,
    }
    #: ``train()`` decays a :class:`~sb3_ad3.DecayingNormalActionNoise` and logs its std (the virtual agents' mixin
    #: does it for hosts that do not)
    decays_action_noise: ClassVar[bool] = True
    policy: AD3Policy
    actor: Actor
    actor_target: Actor
    critic: ContinuousCritic
    critic_target: ContinuousCritic
    weight: WeightNetwork
    weight_target: WeightNetwork

    def __init__(
        self,
        policy: str | type[AD3Policy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
        policy_delay: int = 1,
        target_policy_noise: float = 0.0,
        target_noise_clip: float = 0.0,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
        *,
        # AD3's own parameters come after all of TD3's, keyword-only: every positional slot means what it does in TD3
        weight_learning_rate: float | Schedule | None = None,
        sign_rule: SignRule = "text",
        precision: Precision = "fp32",
        actor_objective: ActorObjective = "adaptive",
        fixed_weight: float = 0.5,
    ):
        check_hyperparameters(
            learning_rate=learning_rate,
            weight_learning_rate=weight_learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            policy_delay=policy_delay,
            target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip,
        )
        if sign_rule not in SIGN_RULES:
            raise ValueError(f"sign_rule must be one of {SIGN_RULES}, got {sign_rule!r}")
        check_precision(precision)
        check_actor_objective(actor_objective, fixed_weight)
        env = continuous_action_env(type(self).__name__, env, verbose)
        super().__init__(
            policy,
            env,
            learning_rate,
            buffer_size,
            learning_starts,
            batch_size,
            tau,
            gamma,
            train_freq,
            gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            n_steps=n_steps,
            policy_kwargs=policy_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            seed=seed,
            sde_support=False,
            supported_action_spaces=(spaces.Box,),
            support_multi_env=True,
        )
        self.weight_learning_rate = learning_rate if weight_learning_rate is None else weight_learning_rate
        self.policy_delay = policy_delay
        self.target_policy_noise = target_policy_noise
        self.target_noise_clip = target_noise_clip
        self.sign_rule = sign_rule
        self.precision = precision
        self.actor_objective = actor_objective
        self.fixed_weight = float(fixed_weight)
        #: the class that built the model, saved with it and checked when a file is loaded
        self.algorithm_name = type(self).__name__

        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        # a file being loaded is one of this family: trained on a replay buffer, with AD3's networks
        check_family(self, trained_on_virtual_agents=isinstance(self, VirtualAgentsMixin))
        super()._setup_model()
        resolve_dtype(self.precision, self.device)  # a device without native bf16 warns here, at the user's line
        bind_noise(self.action_noise, self.action_space)
        self._create_aliases()
        self.weight_lr_schedule = FloatSchedule(self.weight_learning_rate)
        update_learning_rate(self.weight.optimizer, self.weight_lr_schedule(1.0))
        # Running mean and running var (batch norm), copied to the targets as in SB3's TD3
        self.batch_norm_stats = (
            get_parameters_by_name(self.actor, ["running_"])
            + get_parameters_by_name(self.critic, ["running_"])
            + get_parameters_by_name(self.weight, ["running_"])
        )
        self.batch_norm_stats_target = (
            get_parameters_by_name(self.actor_target, ["running_"])
            + get_parameters_by_name(self.critic_target, ["running_"])
            + get_parameters_by_name(self.weight_target, ["running_"])
        )
        # The parameters of the four networks and of their targets, for the soft updates of eq. 10: each once (with
        # share_features_extractor the actor's features extractor is also the critic's)
        pairs = dict(
            zip(
                (*self.critic.parameters(), *self.actor.parameters(), *self.weight.parameters()),
                (*self.critic_target.parameters(), *self.actor_target.parameters(), *self.weight_target.parameters()),
                strict=True,
            )
        )
        self._polyak_online, self._polyak_target = list(pairs), list(pairs.values())

    def _create_aliases(self) -> None:
        self.actor = self.policy.actor
        self.actor_target = self.policy.actor_target
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target
        self.weight = self.policy.weight
        self.weight_target = self.policy.weight_target

    def value_estimates(self, obs: th.Tensor, actions: th.Tensor) -> dict[str, th.Tensor]:
        """Per-state value estimates of ``actions`` for measuring overestimation
        (:func:`sb3_ad3.common.callbacks.q_estimates`): ``estimate``, the combined value the actor
        ascends, ``(1 - lambda(s)) Q1 + lambda(s) Q2`` (eq. 9) with the online weight head, and ``lambda``.
        The ablations report theirs: with ``actor_objective="fixed"`` the combination at ``fixed_weight`` (and
        that constant as ``lambda``), with ``"min"`` min(Q1, Q2) (and no ``lambda``)."""
        q1, q2 = self.critic(obs, actions)
        if self.actor_objective == "min":  # the ablation's actor ascends TD3's min(Q1, Q2); lambda is unused
            return {"estimate": th.min(q1, q2).reshape(-1)}
        weight = self.weight(obs) if self.actor_objective == "adaptive" else th.full_like(q1, self.fixed_weight)
        return {"estimate": th.lerp(q1, q2, weight).reshape(-1), "lambda": weight.reshape(-1)}

    def _sample_batch(self, batch_size: int) -> ReplayBufferSamples:
        """The minibatch of one iteration (Algorithm 1, line 10). UAD3 overrides the data source."""
        return self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        # Switch to train mode (this affects batch norm / dropout)
        self.policy.set_training_mode(True)
        # Update learning rates according to their schedules
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        weight_lr = self.weight_lr_schedule(self._current_progress_remaining)
        update_learning_rate(self.weight.optimizer, weight_lr)
        if self.actor_objective == "adaptive":  # (the ablations train no weight)
            self.logger.record("train/weight_learning_rate", weight_lr)

        critic_stats: list[th.Tensor] = []
        full_stats: list[AD3Stats] = []
        # fp32 products on the fastest kernel that computes them in fp32 on this CPU (sb3_ad3.common.precision)
        with self.fp32_matmul(batch_size):
            for _ in range(gradient_steps):
                self._n_updates += 1
                replay_data = self._sample_batch(batch_size)
                stats = self.update(replay_data, update_policy=self._n_updates % self.policy_delay == 0)
                if isinstance(stats, AD3Stats):
                    full_stats.append(stats)
                else:
                    critic_stats.append(stats)

        set_noise_num_updates(self.action_noise, self._n_updates)  # Var_dr, once per update
        self._log_stats(critic_stats, full_stats)

    def update(self, data: ReplayBufferSamples, update_policy: bool = True) -> AD3Stats | th.Tensor:
        """One AD3 iteration on the minibatch ``data`` (Algorithm 1, lines 11-15), steps 0-5.

        Returns the iteration's statistics as tensors: an :class:`AD3Stats` when the actor, the weight and the
        targets were updated, else a tensor of the two critic losses and Q means. The ablations
        (``actor_objective`` "fixed" or "min") have their own update (:func:`sb3_ad3.ad3.ablations.update`).
        With ``precision="bf16"`` the network passes run under ``torch.autocast`` in bf16, except those that
        eq. 8's sign is computed from (steps 0 and 3), which stay fp32 (:mod:`sb3_ad3.common.precision`).
        """
        if self.actor_objective != "adaptive":
            stats = ablations.update(self, data, update_policy)
            return AD3Stats(**stats) if isinstance(stats, dict) else stats
        obs, actions, next_obs = data.observations, data.actions, data.next_observations
        discounts = data.discounts if data.discounts is not None else self.gamma
        with autocast(self.precision, self.device):
            if update_policy:
                # Step 0 (eqs. 8, 9): the old combined value, with the actor, critics and lambda of iteration
                # i-1. The actor and the weight head do not change before steps 2 and 4, so their outputs
                # here are kept (with their graphs) for those steps.
                with fp32_passes(self.device):
                    pi_actions = self.actor(obs)
                    weight = self.weight(obs)
                    with th.no_grad():
                        q1_old, q2_old = self.critic(obs, pi_actions.detach())
                        old_combined = ((1 - weight) * q1_old + weight * q2_old).mean()  # eq. 9

            # Step 1 (eqs. 3, 4): each critic against its OWN target, not TD3's min of the two.
            with th.no_grad():
                next_actions = self.actor_target(next_obs)
                if self.target_policy_noise > 0:  # TD3's target smoothing (not in the paper; off by default)
                    noise = th.randn_like(next_actions).mul_(self.target_policy_noise)
                    noise = noise.clamp_(-self.target_noise_clip, self.target_noise_clip)
                    next_actions = (next_actions + noise).clamp_(-1.0, 1.0)
                next_q1, next_q2 = self.critic_target(next_obs, next_actions)
                target_q1 = data.rewards + (1.0 - data.dones) * discounts * next_q1
                target_q2 = data.rewards + (1.0 - data.dones) * discounts * next_q2
            q1, q2 = self.critic(obs, actions)
            critic1_loss = F.mse_loss(q1, target_q1)
            critic2_loss = F.mse_loss(q2, target_q2)
            self.critic.optimizer.zero_grad()
            # The two losses touch disjoint parameters, and Adam acts per parameter: one backward of their
            # sum and one step give exactly the two independent updates of eqs. 3 and 4.
            (critic1_loss + critic2_loss).backward()
            self.critic.optimizer.step()

            if not update_policy:
                return th.stack([critic1_loss.detach(), critic2_loss.detach(), q1.detach().mean(), q2.detach().mean()])

            # Step 2 (eq. 6): the actor ascends the combined value with the TARGET weight lambda'. The
            # gradient goes to the actor's parameters only (``inputs``), through the critics' actions.
            with th.no_grad():
                weight_target = self.weight_target(obs)
            q1_pi, q2_pi = self.critic(obs, pi_actions)
            actor_loss = -((1 - weight_target) * q1_pi + weight_target * q2_pi).mean()
            self.actor.optimizer.zero_grad()
            actor_loss.backward(inputs=list(self.actor.parameters()))
            self.actor.optimizer.step()

            # Step 3 (eq. 8): the sign, from the pessimistic value of the new policy under the new critics
            # (min over lambda of eq. 9 = min of the two critics) against the old combined value.
            with th.no_grad(), fp32_passes(self.device):
                q1_new, q2_new = self.critic(obs, self.actor(obs))
                sign = sign_of(th.min(q1_new, q2_new).mean() - old_combined, self.sign_rule)

            # Step 4 (eq. 7): lambda minimises Sign * combined value at the new policy (Q detached).
            weight_loss = sign * ((1 - weight) * q1_new + weight * q2_new).mean()
            self.weight.optimizer.zero_grad()
            weight_loss.backward()
            self.weight.optimizer.step()

            # Step 5 (eq. 10): soft updates of omega', Omega', theta' and lambda' (SB3's polyak_update).
            polyak_update(self._polyak_online, self._polyak_target, self.tau)
            # the batch-norm running statistics are copied to the targets, as SB3's TD3 does
            polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)

        weight_old = weight.detach()
        return AD3Stats(
            critic1_loss=critic1_loss.detach(),
            critic2_loss=critic2_loss.detach(),
            q1_mean=q1.detach().mean(),
            q2_mean=q2.detach().mean(),
            actor_loss=actor_loss.detach(),
            weight_loss=weight_loss.detach(),
            weight_mean=weight_old.mean(),
            weight_std=weight_old.std() if weight_old.shape[0] > 1 else th.zeros_like(weight_old[0, 0]),
            sign_positive=(sign > 0).to(weight_old.dtype),
        )

    def _log_stats(self, critic_stats: list[th.Tensor], full_stats: list[AD3Stats]) -> None:
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        critic_rows = [th.stack(list(s[:4])) for s in full_stats] + critic_stats
        if critic_rows:
            critic1_loss, critic2_loss, q1_mean, q2_mean = th.stack(critic_rows).mean(0).tolist()
            self.logger.record("train/critic1_loss", critic1_loss)
            self.logger.record("train/critic2_loss", critic2_loss)
            self.logger.record("train/critic_loss", critic1_loss + critic2_loss)
            self.logger.record("train/q1_mean", q1_mean)
            self.logger.record("train/q2_mean", q2_mean)
        if full_stats:
            rows = th.stack([th.stack(list(s[4:])) for s in full_stats]).tolist()
            actor_loss, weight_loss = (float(np.mean([row[k] for row in rows])) for k in (0, 1))
            self.logger.record("train/actor_loss", actor_loss)
        if full_stats and self.actor_objective == "adaptive":  # (the ablations learn no weight)
            self.logger.record("train/weight_loss", weight_loss)
            # Averaged over all updates since the last dump (not just the last train() call), so that
            # with train_freq=1 the sign's frequency is a frequency, not the last update's 0 or 1: SB3's
            # record_mean, once per update.
            for _, _, weight_mean, weight_std, sign_positive in rows:
                self.logger.record_mean("train/weight_mean", weight_mean)
                self.logger.record_mean("train/weight_std", weight_std)
                self.logger.record_mean("train/sign_positive_frac", sign_positive)
        record_noise_std(self.logger, self.action_noise, self.action_space)

    def _store_transition(
        self,
        replay_buffer: ReplayBuffer,
        buffer_action: np.ndarray,
        new_obs: np.ndarray | dict[str, np.ndarray],
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        _check_finite(new_obs, reward)
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)

    def learn(
        self: SelfAD3,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "AD3",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfAD3:
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    def set_parameters(
        self,
        load_path_or_dict: str | dict[str, th.Tensor],
        exact_match: bool = True,
        device: th.device | str = "auto",
    ) -> None:
        """SB3's ``set_parameters``. A file's (or dict's) tensors that do not fit these networks give a
        :class:`~sb3_ad3.common.checks.NetworkMismatchError` (a ``ValueError``) that names the source and lists
        the mismatches once. A TD3 file's actor and critics load with ``exact_match=False``: the weight head,
        which TD3 has not, keeps its initial values (``docs/checkpoints.md``)."""
        try:
            super().set_parameters(load_path_or_dict, exact_match=exact_match, device=device)
        except RuntimeError as error:  # torch's load_state_dict: missing, unexpected or differently shaped tensors
            source = "the saved parameters" if isinstance(load_path_or_dict, dict) else repr(load_path_or_dict)
            raise NetworkMismatchError(
                f"Could not load {source} into this {type(self).__name__}: they do not match the networks built from "
                f"its settings (or from the policy_kwargs/custom_objects given to load): {error}"
            ) from None

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "actor",
            "critic",
            "actor_target",
            "critic_target",
            "weight",
            "weight_target",
            "batch_norm_stats",
            "batch_norm_stats_target",
            "_polyak_online",
            "_polyak_target",
        ]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts = ["policy", "actor.optimizer", "critic.optimizer", "weight.optimizer"]
        return state_dicts, []


def td3_parameters(path: str | Path | io.BufferedIOBase) -> dict[str, Any]:
    """The actor's and critics' parameters (and their optimizers') of a file of AD3's family, in the keys of a
    TD3 policy: ``TD3(...).set_parameters(td3_parameters(path))`` (also DDPG's, with ``exact_match=False``).
    SB3's ``TD3.set_parameters(path, exact_match=False)`` of the file itself stops at the weight head's optimizer
    (``ValueError: Key weight.optimizer is an invalid object name``: TD3 has no weight head)."""
    params = cast(dict[str, Any] | None, load_from_zip_file(path, device="cpu", print_system_info=False)[1])
    if params is None or "weight.optimizer" not in params:
        raise ValueError(f"{path!r} is not a file of AD3's family (no weight head's optimizer in it)")
    policy = {
        key: value for key, value in params["policy"].items() if not key.startswith(("weight.", "weight_target."))
    }
    return {
        "policy": policy,
        "actor.optimizer": params["actor.optimizer"],
        "critic.optimizer": params["critic.optimizer"],
    }


def _check_finite(new_obs: np.ndarray | dict[str, np.ndarray], reward: np.ndarray) -> None:
    """Refuse NaN/inf before it reaches the replay buffer (it would silently poison every critic)."""
    values = new_obs.values() if isinstance(new_obs, dict) else (new_obs,)
    for value in values:
        if not np.isfinite(value).all():
            raise ValueError(f"The environment returned a non-finite observation (NaN or inf): {value}")
    if not np.isfinite(reward).all():
        raise ValueError(f"The environment returned a non-finite reward (NaN or inf): {reward}")
