"""One AD3 gradient step, checked against the paper's equations written out in plain torch.

Tiny networks, fixed weights, a fixed minibatch, plain SGD (so every parameter change is
lr * gradient of the equation in question). The reference below never calls the algorithm's
code: it recomputes eqs. 3, 4, 6, 7, 8, 9 and 10 on copies of the networks.
"""

import copy

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.type_aliases import ReplayBufferSamples

import sb3_ad3.ad3.ad3 as ad3_module
from sb3_ad3 import AD3

LR = 0.05
TAU = 0.3
GAMMA = 0.9
BATCH = 6


def make_model(sign_rule: str = "text", weight_type: str = "state") -> AD3:
    th.manual_seed(0)
    model = AD3(
        "MlpPolicy",
        gym.make("Pendulum-v1"),
        learning_rate=LR,
        tau=TAU,
        gamma=GAMMA,
        batch_size=BATCH,
        sign_rule=sign_rule,
        policy_kwargs=dict(
            net_arch=[5],
            weight_net_arch=[4],
            weight_type=weight_type,
            optimizer_class=th.optim.SGD,
            optimizer_kwargs={},
        ),
        seed=0,
        device="cpu",
    )
    # Targets different from the online networks, so that using one for the other, or
    # skipping a soft update, changes the result.
    gen = th.Generator().manual_seed(1)
    with th.no_grad():
        for target in (model.actor_target, model.critic_target, model.weight_target):
            for param in target.parameters():
                param.add_(0.3 * th.randn(param.shape, generator=gen))
        # Spread the weight head's outputs inside (0, 1) (it starts at 0.5 everywhere).
        for param in (*model.weight.parameters(), *model.weight_target.parameters()):
            param.add_(0.2 * th.randn(param.shape, generator=gen))
    return model


def make_batch(seed: int = 3, reward_shift: float = 0.0) -> ReplayBufferSamples:
    """A fixed minibatch; a large ``reward_shift`` lifts the critics enough that x >= 0 in eq. 8."""
    gen = th.Generator().manual_seed(seed)
    obs = th.randn(BATCH, 3, generator=gen)
    next_obs = th.randn(BATCH, 3, generator=gen)
    actions = th.rand(BATCH, 1, generator=gen) * 2 - 1
    rewards = th.randn(BATCH, 1, generator=gen) + reward_shift
    dones = th.tensor([[0.0], [1.0], [0.0], [0.0], [1.0], [0.0]])
    return ReplayBufferSamples(obs, actions, next_obs, dones, rewards)


def sgd_step(module: th.nn.Module, loss: th.Tensor, lr: float, ascend: bool = False) -> None:
    params = list(module.parameters())
    grads = th.autograd.grad(loss, params, allow_unused=True)
    with th.no_grad():
        for param, grad in zip(params, grads, strict=True):
            if grad is not None:
                param.add_(grad, alpha=lr if ascend else -lr)


def q_net(critic, k, inputs):
    """Critic k (0: Q1 with parameters omega, 1: Q2 with Omega) as a plain MLP of its own slices."""
    hidden = inputs
    for i, (weight, bias) in enumerate(zip(critic.weights, critic.biases, strict=True)):
        hidden = hidden @ weight[k] + bias[k]
        if i < len(critic.weights) - 1:
            hidden = th.relu(hidden)
    return hidden


def q_values(critic, obs, actions):
    inputs = th.cat([obs, actions], dim=1)
    return q_net(critic, 0, inputs), q_net(critic, 1, inputs)


def reference_step(
    model: AD3, data: ReplayBufferSamples, sign_rule: str, target_noise: th.Tensor | None = None
) -> dict[str, th.nn.Module]:
    """The paper's iteration, written out: returns the updated copies of all eight networks.

    ``target_noise``: TD3's target smoothing (not in the paper), the noise already scaled and clipped,
    added to the target actor's actions of eqs. 3, 4 before they are clipped to [-1, 1]."""
    actor, actor_t = copy.deepcopy(model.actor), copy.deepcopy(model.actor_target)
    critic, critic_t = copy.deepcopy(model.critic), copy.deepcopy(model.critic_target)
    weight, weight_t = copy.deepcopy(model.weight), copy.deepcopy(model.weight_target)
    s, a, r, s2, d = data.observations, data.actions, data.rewards, data.next_observations, data.dones

    def lam(net, obs):
        raw = net.net(obs) if hasattr(net, "net") else net.raw_weight.expand(obs.shape[0], 1)
        return raw.clamp(0, 1)

    # Old combined value, eq. 9 with the networks of iteration i-1 (eq. 8's second term).
    with th.no_grad():
        q1o, q2o = q_values(critic, s, actor.mu(s))
        lam_old = lam(weight, s)
        old = ((1 - lam_old) * q1o + lam_old * q2o).mean()

    # Eqs. 3, 4: each critic against its own target.
    with th.no_grad():
        a2 = actor_t.mu(s2)
        if target_noise is not None:
            a2 = (a2 + target_noise).clamp(-1.0, 1.0)
        y1 = r + GAMMA * (1 - d) * q_net(critic_t, 0, th.cat([s2, a2], 1))
        y2 = r + GAMMA * (1 - d) * q_net(critic_t, 1, th.cat([s2, a2], 1))
    q1, q2 = q_values(critic, s, a)
    loss_omega = ((y1 - q1) ** 2).mean()
    loss_Omega = ((y2 - q2) ** 2).mean()
    # Each loss moves only its own critic's slices of the stacked parameters
    grads_omega = th.autograd.grad(loss_omega, list(critic.parameters()))
    grads_Omega = th.autograd.grad(loss_Omega, list(critic.parameters()))
    with th.no_grad():
        for param, g1, g2 in zip(critic.parameters(), grads_omega, grads_Omega, strict=True):
            assert not (g1[1].any() or g2[0].any())
            param.sub_(LR * (g1 + g2))

    # Eq. 6: the actor ascends the combined value with the target weight lambda'.
    with th.no_grad():
        lam_t = lam(weight_t, s)
    q1p, q2p = q_values(critic, s, actor.mu(s))
    j_theta = ((1 - lam_t) * q1p + lam_t * q2p).mean()
    sgd_step(actor, j_theta, LR, ascend=True)

    # Eq. 8: sign from min(Q1, Q2) at the new policy against the old combined value.
    with th.no_grad():
        q1n, q2n = q_values(critic, s, actor.mu(s))
        x = th.min(q1n, q2n).mean() - old
    if sign_rule == "text":
        sign = 1.0 if x < 0 else -1.0  # "I(x) produces 1 when x is negative, and vice versa"
    else:
        sign = 1.0 if x >= 0 else -1.0

    # Eq. 7: lambda minimises Sign * combined value at the new policy.
    lam_now = lam(weight, s)
    j_lambda = ((1 - lam_now) * q1n + lam_now * q2n).mean() * sign
    sgd_step(weight, j_lambda, LR)

    # Eq. 10: soft updates of the four targets.
    with th.no_grad():
        for online, target in ((critic, critic_t), (actor, actor_t), (weight, weight_t)):
            for p, pt in zip(online.parameters(), target.parameters(), strict=True):
                pt.mul_(1 - TAU).add_(TAU * p)
    return dict(
        actor=actor, actor_target=actor_t, critic=critic, critic_target=critic_t, weight=weight, weight_target=weight_t
    )


def assert_networks_equal(model: AD3, expected: dict[str, th.nn.Module]) -> None:
    for name, reference in expected.items():
        mine = getattr(model, name)
        for (pname, p), (_, q) in zip(mine.named_parameters(), reference.named_parameters(), strict=True):
            th.testing.assert_close(p, q, rtol=1e-5, atol=1e-6, msg=lambda m, n=name, pn=pname: f"{n}.{pn}: {m}")


def changed(model: AD3, before: AD3) -> bool:
    return any(
        not th.equal(p, q)
        for name in ("actor", "critic", "weight", "actor_target", "critic_target", "weight_target")
        for p, q in zip(getattr(model, name).parameters(), getattr(before, name).parameters(), strict=True)
    )


@pytest.mark.parametrize("reward_shift", [0.0, 20.0])
@pytest.mark.parametrize("sign_rule", ["text", "proof"])
@pytest.mark.parametrize("weight_type", ["state", "scalar"])
def test_one_update_matches_equations(sign_rule, weight_type, reward_shift):
    model = make_model(sign_rule, weight_type)
    data = make_batch(reward_shift=reward_shift)
    expected = reference_step(model, data, sign_rule)
    before = copy.deepcopy(model.policy)
    stats = model.update(data)
    assert changed(model.policy, before)
    assert_networks_equal(model, expected)
    # the fixture's x of eq. 8 is negative without the reward shift and non-negative with it
    assert stats.sign_positive.item() == float((reward_shift == 0.0) == (sign_rule == "text"))


@pytest.mark.parametrize("sign_rule", ["text", "proof"])
def test_both_branches_of_the_sign_occur_in_the_fixture(sign_rule):
    """x < 0 with the plain batch, x >= 0 with shifted rewards: both branches of eq. 8 are checked."""
    below = make_model(sign_rule).update(make_batch(reward_shift=0.0)).sign_positive.item()
    above = make_model(sign_rule).update(make_batch(reward_shift=20.0)).sign_positive.item()
    assert (below, above) == ((1.0, 0.0) if sign_rule == "text" else (0.0, 1.0))


@pytest.mark.parametrize("seed", [3, 4, 5, 6, 7, 8])
def test_update_matches_equations_over_batches(seed):
    model = make_model("text")
    data = make_batch(seed)
    expected = reference_step(model, data, "text")
    model.update(data)
    assert_networks_equal(model, expected)


def test_inverted_sign_rule_is_detected(monkeypatch):
    """The hand check has teeth: with the sign of eq. 8 inverted, the weight head differs."""
    model = make_model("text")
    data = make_batch()
    expected = reference_step(model, data, "text")
    original = ad3_module.sign_of
    monkeypatch.setattr(ad3_module, "sign_of", lambda x, rule: -original(x, rule))
    model.update(data)
    with pytest.raises(AssertionError):
        assert_networks_equal(model, expected)


def test_two_updates_use_the_updated_networks():
    """Iteration i+1 starts from iteration i's networks (old value of eq. 8 included)."""
    model = make_model("text")
    first, second = make_batch(3), make_batch(4)
    reference = copy.deepcopy(model)
    expected = reference_step(reference, first, "text")
    for name, module in expected.items():
        getattr(reference.policy, name).load_state_dict(module.state_dict())
    expected = reference_step(reference, second, "text")
    model.update(first)
    model.update(second)
    assert_networks_equal(model, expected)


def test_policy_delay_skips_actor_weight_and_targets():
    model = make_model("text")
    model.policy_delay = 2
    before = copy.deepcopy(model.policy)
    stats = model.update(make_batch(), update_policy=False)
    assert stats.shape == (4,)
    for name in ("actor", "weight", "actor_target", "critic_target", "weight_target"):
        for p, q in zip(getattr(model, name).parameters(), getattr(before, name).parameters(), strict=True):
            assert th.equal(p, q), name
    assert not all(
        th.equal(p, q) for p, q in zip(model.critic.parameters(), before.critic.parameters(), strict=True)
    )


def test_critic_parameters_get_no_gradient_from_the_actor_step():
    """Step 2 (eq. 6) moves the actor only: the critics' parameters get a gradient once per update, from
    their own losses (eqs. 3, 4), and nothing from the actor's loss passing through them."""
    model = make_model("text")
    data = make_batch()
    # the gradient of eqs. 3 + 4 alone, on copies of the networks before the update
    critic, critic_t, actor_t = (copy.deepcopy(m) for m in (model.critic, model.critic_target, model.actor_target))
    s, a, r, s2, d = data.observations, data.actions, data.rewards, data.next_observations, data.dones
    with th.no_grad():
        a2 = actor_t.mu(s2)
        y1 = r + GAMMA * (1 - d) * q_net(critic_t, 0, th.cat([s2, a2], 1))
        y2 = r + GAMMA * (1 - d) * q_net(critic_t, 1, th.cat([s2, a2], 1))
    q1, q2 = q_values(critic, s, a)
    expected = th.autograd.grad(((y1 - q1) ** 2).mean() + ((y2 - q2) ** 2).mean(), list(critic.parameters()))
    calls = [0]
    hooks = [p.register_hook(lambda grad: calls.__setitem__(0, calls[0] + 1)) for p in model.critic.parameters()]
    try:
        model.update(data)
    finally:
        for hook in hooks:
            hook.remove()
    assert calls[0] == len(expected)  # one gradient per parameter: the critic loss's backward only
    for param, grad in zip(model.critic.parameters(), expected, strict=True):
        th.testing.assert_close(param.grad, grad, rtol=1e-5, atol=1e-7)
    assert all(p.requires_grad for p in model.critic.parameters())  # and the freeze is lifted afterwards


@pytest.mark.parametrize("clip", [0.5, 10.0])
def test_target_policy_noise_changes_only_the_targets_of_the_critics(clip):
    """TD3's smoothing: eps ~ N(0, sigma), clipped to [-c, c], added to the target actor's actions of eqs.
    3, 4, which are clipped to [-1, 1]; the same draws written out give the same networks."""
    model = make_model("text")
    sigma = 0.8
    model.target_policy_noise, model.target_noise_clip = sigma, clip
    data = make_batch()
    th.manual_seed(5)
    noise = (sigma * th.randn(BATCH, 1)).clamp(-clip, clip)  # the update's first (and only) draw
    with th.no_grad():
        noisy = model.actor_target(data.next_observations) + noise
    clipped = noise.abs() == clip
    assert clipped.any() == (clip < 1) and not clipped.all()  # the clip acts, in the first case only
    assert (noisy.abs() > 1).any() == (clip > 1)  # the clip of the noisy action to [-1, 1], in the second
    expected = reference_step(model, data, "text", target_noise=noise)
    without = reference_step(model, data, "text")
    th.manual_seed(5)
    model.update(data)
    assert_networks_equal(model, expected)
    with pytest.raises(AssertionError):  # the noise made a difference
        assert_networks_equal(model, without)


def test_sign_functions():
    x = th.tensor([-1.0, 0.0, 2.0])
    np.testing.assert_array_equal(ad3_module.sign_of(x, "text").numpy(), [1.0, -1.0, -1.0])
    np.testing.assert_array_equal(ad3_module.sign_of(x, "proof").numpy(), [-1.0, 1.0, 1.0])
