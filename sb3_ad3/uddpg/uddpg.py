from typing import Any, ClassVar

import torch as th
from stable_baselines3 import DDPG
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_ad3.common.precision import Precision, PrecisionTrainMixin
from sb3_ad3.common.virtual_agents import VirtualAgentsMixin
from sb3_ad3.uddpg.policies import CnnPolicy, MlpPolicy, MultiInputPolicy, TD3Policy


class UDDPG(PrecisionTrainMixin, VirtualAgentsMixin, DDPG):
    """
    Unbiased DDPG (UDDPG): SB3's DDPG update (one critic, actor every iteration, no target
    noise) on IID virtual agents instead of a replay buffer, the baseline of the paper's
    Figs. 4-5 (Zhang & Huang, "Unbiased Deep Reinforcement Learning", arXiv 2005.07782).

    Same data source and counting as :class:`sb3_ad3.UAD3`: one iteration samples
    ``n_samples`` IID states, acts with the current actor plus noise, steps each once, and
    does one DDPG update on exactly those transitions; it counts ``n_samples`` timesteps.

    The generic hyperparameters default to SB3's DDPG defaults (learning rate 1e-3, tau 0.005,
    gamma 0.99); ``n_samples`` is Table 1's "Sample". The paper's values (Table 1: learning rates
    0.001, tau 0.01, gamma 0.9, per-task noise and budgets) are in ``hyperparams/uddpg.yml``.

    ``policy``, ``env`` and ``learning_rate`` are positional as in ``DDPG``; the rest are keyword-only, because
    ``DDPG``'s next positional parameter, ``buffer_size``, has no counterpart on the virtual agents.

    :param policy: The policy model to use (MlpPolicy, ...), DDPG's policies
    :param env: The environment; it must have a batched model. The virtual agents step as the env does:
        its action and reward wrappers (RescaleAction, ClipAction, TransformReward, ...) are composed with
        the model, and a wrapper that cannot be is refused by name (:func:`sb3_ad3.envs.get_batched_model`)
    :param n_samples: number of IID virtual agents per iteration (Table 1 "Sample" = 200)
    :param learning_rate: learning rate of the actor and the critic (LR_a, LR_c), SB3's 1e-3 (Table 1: 0.001)
    :param tau: the soft update coefficient, SB3's DDPG default 0.005 (Table 1: 0.01)
    :param gamma: the discount factor, SB3's 0.99 (Table 1: 0.9)
    :param action_noise: exploration noise, e.g. :class:`sb3_ad3.DecayingNormalActionNoise`
        (decayed per update here, as Table 1's Var_dr)
    :param precision: ``"fp32"`` (default) or ``"bf16"``: DDPG's update under ``torch.autocast`` in bf16
        (``sb3_ad3.common.precision.PrecisionTrainMixin``); no native bf16 warns once and runs fp32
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
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
        precision: Precision = "fp32",
    ):
        # DDPG's positional slots keep DDPG's meaning: after the learning rate comes DDPG's buffer_size, which the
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
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )
