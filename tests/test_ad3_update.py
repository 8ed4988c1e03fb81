"""One AD3 gradient step, checked against the paper's equations written out in plain torch.

Tiny networks, fixed weights, a fixed minibatch, plain SGD (so every parameter change is
lr * gradient of the equation in question). The reference (``reference_step``, in ``conftest.py``
with the model and the minibatch) never calls the algorithm's code: it recomputes eqs. 3, 4, 6, 7,
8, 9 and 10 on copies of the networks.
"""

import copy

import numpy as np
import pytest
import torch as th

import sb3_ad3.ad3.ad3 as ad3_module
from sb3_ad3 import AD3


def changed(model: AD3, before: AD3) -> bool:
    return any(
        not th.equal(p, q)
        for name in ("actor", "critic", "weight", "actor_target", "critic_target", "weight_target")
        for p, q in zip(getattr(model, name).parameters(), getattr(before, name).parameters(), strict=True)
    )


@pytest.mark.parametrize("reward_shift", [0.0, 20.0])
@pytest.mark.parametrize("sign_rule", ["text", "proof"])
@pytest.mark.parametrize("weight_type", ["state", "scalar"])
def test_one_update_matches_equations(
    sign_rule, weight_type, reward_shift, make_model, make_batch, reference_step, assert_networks_equal
):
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
def test_both_branches_of_the_sign_occur_in_the_fixture(sign_rule, make_model, make_batch):
    """x < 0 with the plain batch, x >= 0 with shifted rewards: both branches of eq. 8 are checked."""
    below = make_model(sign_rule).update(make_batch(reward_shift=0.0)).sign_positive.item()
    above = make_model(sign_rule).update(make_batch(reward_shift=20.0)).sign_positive.item()
    assert (below, above) == ((1.0, 0.0) if sign_rule == "text" else (0.0, 1.0))


@pytest.mark.parametrize("seed", [3, 4, 5, 6, 7, 8])
def test_update_matches_equations_over_batches(seed, make_model, make_batch, reference_step, assert_networks_equal):
    model = make_model("text")
    data = make_batch(seed)
    expected = reference_step(model, data, "text")
    model.update(data)
    assert_networks_equal(model, expected)


def test_inverted_sign_rule_is_detected(monkeypatch, make_model, make_batch, reference_step, assert_networks_equal):
    """The hand check has teeth: with the sign of eq. 8 inverted, the weight head differs."""
    model = make_model("text")
    data = make_batch()
    expected = reference_step(model, data, "text")
    original = ad3_module.sign_of
    monkeypatch.setattr(ad3_module, "sign_of", lambda x, rule: -original(x, rule))
    model.update(data)
    with pytest.raises(AssertionError):
        assert_networks_equal(model, expected)


def test_two_updates_use_the_updated_networks(make_model, make_batch, reference_step, assert_networks_equal):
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


def test_policy_delay_skips_actor_weight_and_targets(make_model, make_batch):
    model = make_model("text")
    model.policy_delay = 2
    before = copy.deepcopy(model.policy)
    stats = model.update(make_batch(), update_policy=False)
    assert stats.shape == (4,)
    for name in ("actor", "weight", "actor_target", "critic_target", "weight_target"):
        for p, q in zip(getattr(model, name).parameters(), getattr(before, name).parameters(), strict=True):
            assert th.equal(p, q), name
    assert not all(th.equal(p, q) for p, q in zip(model.critic.parameters(), before.critic.parameters(), strict=True))


def test_critic_parameters_get_no_gradient_from_the_actor_step(make_model, make_batch, q_net, q_values, hand_check):
    """Step 2 (eq. 6) moves the actor only: the critics' parameters get a gradient once per update, from
    their own losses (eqs. 3, 4), and nothing from the actor's loss passing through them."""
    model = make_model("text")
    data = make_batch()
    # the gradient of eqs. 3 + 4 alone, on copies of the networks before the update
    critic, critic_t, actor_t = (copy.deepcopy(m) for m in (model.critic, model.critic_target, model.actor_target))
    s, a, r, s2, d = data.observations, data.actions, data.rewards, data.next_observations, data.dones
    with th.no_grad():
        a2 = actor_t.mu(s2)
        y1 = r + hand_check.gamma * (1 - d) * q_net(critic_t, 0, th.cat([s2, a2], 1))
        y2 = r + hand_check.gamma * (1 - d) * q_net(critic_t, 1, th.cat([s2, a2], 1))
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
def test_target_policy_noise_changes_only_the_targets_of_the_critics(
    clip, make_model, make_batch, reference_step, assert_networks_equal, hand_check
):
    """TD3's smoothing: eps ~ N(0, sigma), clipped to [-c, c], added to the target actor's actions of eqs.
    3, 4, which are clipped to [-1, 1]; the same draws written out give the same networks."""
    model = make_model("text")
    sigma = 0.8
    model.target_policy_noise, model.target_noise_clip = sigma, clip
    data = make_batch()
    th.manual_seed(5)
    noise = (sigma * th.randn(hand_check.batch_size, 1)).clamp(-clip, clip)  # the update's first (and only) draw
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


@pytest.mark.parametrize("actor_objective", ["fixed", "min"])
def test_ablations_of_the_weight_match_their_equations(
    actor_objective, make_model, make_batch, reference_step, assert_networks_equal
):
    """lambda' fixed (eq. 6 with a constant), or the actor on min(Q1, Q2): the same critic step (eqs. 3, 4) and
    soft updates (eq. 10) as AD3, the actor's step its own, the weight head untouched."""
    # the scalar weight: AD3's lambda' is 0.62, inside (0, 1), so that neither ablation's actor objective coincides
    # with AD3's (with the state weight of the fixture lambda' is clipped to 0 in nearly every state)
    model = make_model("text", "scalar")
    model.actor_objective = actor_objective
    data = make_batch(4)
    expected = reference_step(model, data, "text", actor_objective=actor_objective)
    before = copy.deepcopy(model.policy)
    model.update(data)
    assert_networks_equal(model, expected)
    for p, q in zip(model.weight.parameters(), before.weight.parameters(), strict=True):
        assert th.equal(p, q)  # eqs. 7, 8 skipped
    # the one departure from AD3 is the actor's objective: after the same step the critics are AD3's, the actor is not
    ad3 = make_model("text", "scalar")
    ad3.update(data)
    for name in ("critic", "critic_target"):
        for p, q in zip(getattr(model, name).parameters(), getattr(ad3, name).parameters(), strict=True):
            assert th.equal(p, q), name
    actors = zip(model.actor.parameters(), ad3.actor.parameters(), strict=True)
    assert not all(th.allclose(p, q, atol=1e-5) for p, q in actors)


def test_fixed_weight_is_the_constant_of_eq_6(make_model, make_batch, reference_step, assert_networks_equal):
    """lambda' = 0 is the actor on Q1 alone, 1 on Q2 alone: the constant reaches the actor's step."""
    data = make_batch()
    results = []
    for weight in (0.0, 1.0):
        model = make_model("text")
        model.actor_objective, model.fixed_weight = "fixed", weight
        expected = reference_step(model, data, "text", actor_objective="fixed", fixed_weight=weight)
        model.update(data)
        assert_networks_equal(model, expected)
        results.append([p.clone() for p in model.actor.parameters()])
    assert not all(th.allclose(p, q) for p, q in zip(*results, strict=True))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(actor_objective="mean"), "actor_objective"),
        (dict(actor_objective="fixed", fixed_weight=1.5), "fixed_weight"),
        (dict(actor_objective="fixed", fixed_weight=float("nan")), "fixed_weight"),
        (dict(fixed_weight=0.3), 'actor_objective="fixed"'),
        (dict(actor_objective="fixed", fixed_weight=True), "a number"),
    ],
)
def test_ablation_options_are_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        AD3("MlpPolicy", "Pendulum-v1", device="cpu", **kwargs)


@pytest.mark.parametrize("actor_objective", ["fixed", "min"])
def test_ablations_learn_save_and_load(actor_objective, tmp_path):
    fixed = dict(fixed_weight=0.3) if actor_objective == "fixed" else {}
    model = AD3(
        "MlpPolicy",
        "Pendulum-v1",
        learning_starts=20,
        batch_size=8,
        policy_kwargs=dict(net_arch=[8]),
        actor_objective=actor_objective,
        seed=0,
        device="cpu",
        **fixed,
    )
    weight = [p.clone() for p in model.weight.parameters()]
    model.learn(60)
    assert all(th.equal(p, q) for p, q in zip(model.weight.parameters(), weight, strict=True))
    assert "train/weight_loss" not in model.logger.name_to_value and "train/actor_loss" in model.logger.name_to_value
    obs = th.zeros(4, 3)
    estimates = model.value_estimates(obs, th.zeros(4, 1))
    q1, q2 = model.critic(obs, th.zeros(4, 1))
    if actor_objective == "min":
        assert set(estimates) == {"estimate"}
        th.testing.assert_close(estimates["estimate"], th.min(q1, q2).reshape(-1))
    else:
        th.testing.assert_close(estimates["estimate"], (0.7 * q1 + 0.3 * q2).reshape(-1))
        assert th.all(estimates["lambda"] == 0.3)
    assert "train/weight_learning_rate" not in model.logger.name_to_value
    model.save(tmp_path / "m.zip")
    loaded = AD3.load(tmp_path / "m.zip", device="cpu")
    assert loaded.actor_objective == actor_objective
    assert loaded.fixed_weight == (0.3 if actor_objective == "fixed" else 0.5)


def test_uad3_takes_the_ablations():
    from sb3_ad3 import UAD3

    model = UAD3("MlpPolicy", "Pendulum-v1", n_samples=8, actor_objective="fixed", fixed_weight=0.2, device="cpu")
    assert (model.actor_objective, model.fixed_weight) == ("fixed", 0.2)
    assert AD3("MlpPolicy", "Pendulum-v1", actor_objective="fixed", fixed_weight=np.float32(0.25)).fixed_weight == 0.25
    with pytest.raises(ValueError, match="actor_objective"):
        UAD3("MlpPolicy", "Pendulum-v1", n_samples=8, actor_objective="median", device="cpu")
