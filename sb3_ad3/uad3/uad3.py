from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_ad3.ad3.ad3 import AD3, ActorObjective, SignRule
from sb3_ad3.common.precision import Precision
from sb3_ad3.common.virtual_agents import VirtualAgentsMixin
from sb3_ad3.uad3.policies import AD3Policy, CnnPolicy, MlpPolicy, MultiInputPolicy


class UAD3(VirtualAgentsMixin, AD3):
    """
    Unbiased AD3 (UAD3): AD3's update (Algorithm 1, lines 11-15, shared code) on IID virtual
    agents instead of a replay buffer (Algorithm 2).

    Paper: H. Zhang and W. Huang, "Deep Reinforcement Learning with Adaptive Combined Critics";
    the framework is "Unbiased Deep Reinforcement Learning" (arXiv 2005.07782).

    Each iteration samples ``n_samples`` states IID over the state space through the env's
    batched model (:func:`sb3_ad3.envs.get_batched_model`), acts with the current actor plus
    exploration noise, takes one step from every state, and does one AD3 iteration on exactly
    those transitions. One iteration counts ``n_samples`` timesteps, and ``learn(total_timesteps)`` iterates
    until the count reaches ``total_timesteps``: ``ceil(total_timesteps / n_samples)`` updates (with
    ``n_samples=50``, ``learn(120)`` makes 3 and ``learn(49)`` makes 1); callbacks are
    called once per iteration. The env itself is used for evaluation, spaces and ``predict``.

    The generic hyperparameters default to SB3's TD3 defaults (learning rate 1e-3, tau 0.005,
    gamma 0.99), AD3's own ones to AD3's; ``n_samples`` is Table 1's "Sample". The paper's values
    (Table 1: learning rates 0.001, tau 0.01, gamma 0.9, per-task noise and budgets) are in
    ``hyperparams/uad3.yml``.

    ``policy``, ``env`` and ``learning_rate`` are positional as in ``TD3``; the rest are keyword-only, because
    ``TD3``'s next positional parameter, ``buffer_size``, has no counterpart on the virtual agents.

    :param policy: The policy model to use (MlpPolicy, ...), AD3's policies
    :param env: The environment; it must have a batched model. The virtual agents step as the env does:
        its action and reward wrappers (RescaleAction, ClipAction, TransformReward, ...) are composed with
        the model, and a wrapper that cannot be is refused by name (:func:`sb3_ad3.envs.get_batched_model`)
    :param n_samples: number of IID virtual agents per iteration (Table 1 "Sample" = 200)
    :param learning_rate: learning rate of the actor and both critics, SB3's 1e-3 (Table 1: 0.001)
    :param weight_learning_rate: learning rate of the weight head; ``None`` uses ``learning_rate``
    :param tau: the soft update coefficient of all four targets (eq. 10), SB3's TD3 default 0.005
        (Table 1: 0.01)
    :param gamma: the discount factor, SB3's 0.99 (Table 1: 0.9)
    :param action_noise: exploration noise, e.g. :class:`sb3_ad3.DecayingNormalActionNoise`
        (Gaussian noise is drawn for all agents at once; other noises are called once per agent)
    :param policy_delay: see AD3
    :param target_policy_noise: see AD3
    :param target_noise_clip: see AD3
    :param sign_rule: see AD3
    :param precision: ``"fp32"`` or ``"bf16"`` network passes in the update; see AD3
    :param actor_objective: ``"adaptive"`` (the paper), or the ablations ``"fixed"`` and ``"min"``; see AD3
    :param fixed_weight: lambda of ``actor_objective="fixed"``; see AD3
    :param stats_window_size: Window size for the rollout logging
    :param tensorboard_log: the log location for tensorboard (if None, no logging)
    :param policy_kwargs: additional arguments to be passed to the policy on creation
    :param verbose: Verbosity level
    :param seed: Seed for the pseudo random generators (the virtual agents' states included)
    :param device: Device (cpu, cuda, ...) on which the code should be run.
    :param _init_setup_model: Whether or not to build the network at the creation of the instance
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": MlpPolicy,
        "CnnPolicy": CnnPolicy,
        "MultiInputPolicy": MultiInputPolicy,
    }
    policy: AD3Policy

    def __init__(
        self,
        policy: str | type[AD3Policy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
        *,
        n_samples: int = 200,
        tau: float = 0.005,
        gamma: float = 0.99,
        action_noise: ActionNoise | None = None,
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
        weight_learning_rate: float | Schedule | None = None,
        sign_rule: SignRule = "text",
        precision: Precision = "fp32",
        actor_objective: ActorObjective = "adaptive",
        fixed_weight: float = 0.5,
    ):
        # TD3's positional slots keep TD3's meaning: after the learning rate (TD3's third) comes TD3's buffer_size,
        # which the virtual agents do not have, so everything else is keyword-only
        super().__init__(
            policy,
            env,
            learning_rate,
            n_samples=n_samples,
            tau=tau,
            gamma=gamma,
            action_noise=action_noise,
            policy_delay=policy_delay,
            target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
            weight_learning_rate=weight_learning_rate,
            sign_rule=sign_rule,
            precision=precision,
            actor_objective=actor_objective,
            fixed_weight=fixed_weight,
        )
