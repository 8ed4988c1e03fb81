"""Shared by the tests: AD3's hand-checked update (``tests/test_ad3_update.py``), and its pieces.

Tiny networks, fixed weights, a fixed minibatch, plain SGD (so every parameter change is
lr * gradient of the equation in question). :func:`reference_step` never calls the algorithm's
code: it recomputes eqs. 3, 4, 6, 7, 8, 9 and 10 on copies of the networks. The tests of bf16,
of ``train()``'s schedule and of UAD3's iteration compare against the same reference; they get
these helpers as fixtures (``make_model``, ``make_batch``, ``reference_step``,
``assert_networks_equal``, ``q_net``, ``q_values``) and the settings as ``hand_check``.
"""

import copy
from types import SimpleNamespace

import gymnasium as gym
import pytest
import torch as th
from stable_baselines3.common.type_aliases import ReplayBufferSamples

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
    """Critic k (0: Q1 with parameters omega, 1: Q2 with Omega) written out as matrix products of its own layers
    (SB3's ``qf{k}``: Linear, ReLU, ..., Linear), not through the critic's fused forward."""
    linears = [module for module in critic.q_networks[k] if isinstance(module, th.nn.Linear)]
    hidden = inputs
    for i, linear in enumerate(linears):
        hidden = hidden @ linear.weight.T + linear.bias
        if i < len(linears) - 1:
            hidden = th.relu(hidden)
    return hidden


def q_values(critic, obs, actions):
    inputs = th.cat([obs, actions], dim=1)
    return q_net(critic, 0, inputs), q_net(critic, 1, inputs)


def reference_step(
    model: AD3,
    data: ReplayBufferSamples,
    sign_rule: str,
    target_noise: th.Tensor | None = None,
    actor_objective: str = "adaptive",
    fixed_weight: float = 0.5,
) -> dict[str, th.nn.Module]:
    """The paper's iteration, written out: returns the updated copies of all eight networks.

    ``target_noise``: TD3's target smoothing (not in the paper), the noise already scaled and clipped,
    added to the target actor's actions of eqs. 3, 4 before they are clipped to [-1, 1].
    ``actor_objective``: the ablations of the weight (not in the paper): ``"fixed"``, eq. 6 with lambda' =
    ``fixed_weight``; ``"min"``, the actor ascends min(Q1, Q2); in both, no step of the weight head (eqs. 7, 8)."""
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
    # Each loss moves only its own critic: omega = qf0's parameters, Omega = qf1's
    omega, Omega = list(critic.q_networks[0].parameters()), list(critic.q_networks[1].parameters())
    grads_omega = th.autograd.grad(loss_omega, omega)
    grads_Omega = th.autograd.grad(loss_Omega, Omega)
    with th.no_grad():
        for params, grads in ((omega, grads_omega), (Omega, grads_Omega)):
            for param, grad in zip(params, grads, strict=True):
                param.sub_(LR * grad)

    # Eq. 6: the actor ascends the combined value with the target weight lambda'.
    with th.no_grad():
        lam_t = lam(weight_t, s) if actor_objective == "adaptive" else th.full((s.shape[0], 1), fixed_weight)
    q1p, q2p = q_values(critic, s, actor.mu(s))
    if actor_objective == "min":
        j_theta = th.min(q1p, q2p).mean()
    else:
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

    # Eq. 7: lambda minimises Sign * combined value at the new policy (the ablations learn no weight).
    if actor_objective == "adaptive":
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


# ----- the helpers as fixtures (a test file never imports another test file) -----


@pytest.fixture
def hand_check() -> SimpleNamespace:
    """The settings of the hand-checked update, in SB3's words."""
    return SimpleNamespace(learning_rate=LR, tau=TAU, gamma=GAMMA, batch_size=BATCH)


def _handed_out(helper):
    """A fixture, named as ``helper``, that hands out the plain function ``helper``."""

    @pytest.fixture(name=helper.__name__)
    def fixture():
        return helper

    return fixture


make_model_fixture = _handed_out(make_model)
make_batch_fixture = _handed_out(make_batch)
reference_step_fixture = _handed_out(reference_step)
assert_networks_equal_fixture = _handed_out(assert_networks_equal)
q_net_fixture = _handed_out(q_net)
q_values_fixture = _handed_out(q_values)
