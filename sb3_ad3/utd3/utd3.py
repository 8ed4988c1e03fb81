from typing import Any, ClassVar

import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_ad3.common.precision import Precision, PrecisionTrainMixin
from sb3_ad3.common.virtual_agents import VirtualAgentsMixin
from sb3_ad3.utd3.policies import CnnPolicy, MlpPolicy, MultiInputPolicy, TD3Policy


class UTD3(PrecisionTrainMixin, VirtualAgentsMixin, TD3):
    """
    Unbiased TD3 (UTD3): SB3's TD3 update (clipped double-Q target, delayed actor and target
    updates, target policy smoothing) on IID virtual agents instead of a replay buffer
    (Algorithm 2's data source; Zhang & Huang, "Unbiased Deep Reinforcement Learning",
    arXiv 2005.07782). Not one of the paper's algorithms: a baseline for the unbiased family.

    Same data source and counting as :class:`sb3_ad3.UAD3` and :class:`sb3_ad3.UDDPG`: one
    iteration samples ``n_samples`` IID states, acts with the current actor plus noise, steps
    each once, and does one TD3 update on exactly those transitions; it counts ``n_samples``
    timesteps. ``policy_delay`` counts iterations: with the default 2, the actor and the targets
    move every second iteration.

    Every hyperparameter but ``n_samples`` (Table 1's "Sample") defaults to SB3's TD3 default
    (learning rate 1e-3, tau 0.005, gamma 0.99, policy delay 2, target noise 0.2 clipped at 0.5).
    Table 1's values (learning rates 0.001, tau 0.01, gamma 0.9, per-task noise and budgets) are
    in ``hyperparams/utd3.yml``.

    ``policy``, ``env`` and ``learning_rate`` are positional as in ``TD3``; the rest are keyword-only, because
    ``TD3``'s next positional parameter, ``buffer_size``, has no counterpart on the virtual agents.

    :param policy: The policy model to use (MlpPolicy, ...), TD3's policies
    :param env: The environment; it must have a batched model. The virtual agents step as the env does:
        its action and reward wrappers (RescaleAction, ClipAction, TransformReward, ...) are composed with
        the model, and a wrapper that cannot be is refused by name (:func:`sb3_ad3.envs.get_batched_model`)
    :param n_samples: number of IID virtual agents per iteration (Table 1 "Sample" = 200)
    :param learning_rate: learning rate of the actor and the critics (LR_a, LR_c), SB3's 1e-3
    :param tau: the soft update coefficient, in [0, 1], SB3's TD3 default 0.005 (Table 1: 0.01)
    :param gamma: the discount factor, SB3's 0.99 (Table 1: 0.9)
    :param action_noise: exploration noise, e.g. :class:`sb3_ad3.DecayingNormalActionNoise`
        (decayed per update here, as Table 1's Var_dr)
    :param policy_delay: the actor and the targets are updated every ``policy_delay`` iterations (TD3: 2)
    :param target_policy_noise: std of the Gaussian noise added to the target action (TD3: 0.2)
    :param target_noise_clip: limit of that noise's absolute value (TD3: 0.5)
    :param precision: ``"fp32"`` (default) or ``"bf16"``: TD3's update under ``torch.autocast`` in bf16, as
        UDDPG's (``sb3_ad3.common.precision.PrecisionTrainMixin``); no native bf16 warns once and runs fp32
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
    policy: TD3Policy

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
        *,
        n_samples: int = 200,
        tau: float = 0.005,
        gamma: float = 0.99,
        action_noise: ActionNoise | None = None,
        policy_delay: int = 2,
        target_policy_noise: float = 0.2,
        target_noise_clip: float = 0.5,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
        precision: Precision = "fp32",
    ):
        # TD3's positional slots keep TD3's meaning: after the learning rate comes TD3's buffer_size, which the
        # virtual agents do not have, so everything else is keyword-only
        super().__init__(
            policy,
            env,
            learning_rate,
            precision=precision,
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
        )
