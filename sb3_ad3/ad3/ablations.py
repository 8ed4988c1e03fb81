"""The ablations of AD3's adaptive weight (``actor_objective="fixed"`` or ``"min"``): not the paper's algorithm.

Each is AD3's iteration without the weight head: steps 1 and 5 of :meth:`sb3_ad3.AD3.update` as they are there
(two critics against their own targets, the soft updates of the targets), and in step 2 the actor ascends

- ``"fixed"``: eq. 6 with lambda' = ``fixed_weight`` in every state;
- ``"min"``: TD3's min(Q1, Q2).

Steps 0, 3 and 4 (eqs. 7-9: the old combined value, the sign, the weight's step) are skipped: nothing reads
lambda. Steps 1 and 5 repeat AD3's lines so that the paper's update reads in one place; a test checks that
after the same iteration the critics of an ablation are AD3's, bit for bit.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch as th
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.utils import polyak_update
from torch.nn import functional as F

from sb3_ad3.common.precision import autocast

if TYPE_CHECKING:
    from sb3_ad3.ad3.ad3 import AD3


def update(model: AD3, data: ReplayBufferSamples, update_policy: bool = True) -> dict[str, th.Tensor] | th.Tensor:
    """One iteration of the ablation ``model.actor_objective`` on the minibatch ``data``; returns the fields of
    the :class:`sb3_ad3.ad3.ad3.AD3Stats` of :meth:`sb3_ad3.AD3.update` (for the weight: lambda' and zeros), or
    its tensor of the critics' statistics when ``update_policy`` is false."""
    obs, actions, next_obs = data.observations, data.actions, data.next_observations
    discounts = data.discounts if data.discounts is not None else model.gamma
    with autocast(model.precision, model.device):
        # Step 1 (eqs. 3, 4), as AD3's.
        with th.no_grad():
            next_actions = model.actor_target(next_obs)
            if model.target_policy_noise > 0:
                noise = th.randn_like(next_actions).mul_(model.target_policy_noise)
                noise = noise.clamp_(-model.target_noise_clip, model.target_noise_clip)
                next_actions = (next_actions + noise).clamp_(-1.0, 1.0)
            next_q1, next_q2 = model.critic_target(next_obs, next_actions)
            target_q1 = data.rewards + (1.0 - data.dones) * discounts * next_q1
            target_q2 = data.rewards + (1.0 - data.dones) * discounts * next_q2
        q1, q2 = model.critic(obs, actions)
        critic1_loss = F.mse_loss(q1, target_q1)
        critic2_loss = F.mse_loss(q2, target_q2)
        model.critic.optimizer.zero_grad()
        (critic1_loss + critic2_loss).backward()
        model.critic.optimizer.step()

        if not update_policy:
            return th.stack([critic1_loss.detach(), critic2_loss.detach(), q1.detach().mean(), q2.detach().mean()])

        # Step 2: the ablation's actor objective.
        q1_pi, q2_pi = model.critic(obs, model.actor(obs))
        weight_target = th.full_like(q1_pi, model.fixed_weight)
        if model.actor_objective == "min":
            actor_loss = -th.min(q1_pi, q2_pi).mean()
        else:
            actor_loss = -((1 - weight_target) * q1_pi + weight_target * q2_pi).mean()
        model.actor.optimizer.zero_grad()
        actor_loss.backward(inputs=list(model.actor.parameters()))
        model.actor.optimizer.step()

        # Step 5 (eq. 10), as AD3's (the weight head is not trained; its target follows it unchanged).
        polyak_update(model._polyak_online, model._polyak_target, model.tau)
        polyak_update(model.batch_norm_stats, model.batch_norm_stats_target, 1.0)

    zero = th.zeros((), device=obs.device)
    return dict(
        critic1_loss=critic1_loss.detach(),
        critic2_loss=critic2_loss.detach(),
        q1_mean=q1.detach().mean(),
        q2_mean=q2.detach().mean(),
        actor_loss=actor_loss.detach(),
        weight_loss=zero,
        weight_mean=weight_target.mean().float(),
        weight_std=zero,
        sign_positive=zero,
    )
