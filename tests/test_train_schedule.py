"""What AD3's ``train()`` decides around ``update()``: the policy-delay schedule and the weight head's
learning rate (its value and its schedule), checked through ``train`` and ``learn`` rather than ``update``."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.logger import configure

from sb3_ad3 import AD3

th.set_num_threads(1)


@pytest.fixture
def sgd_model(hand_check):
    """The hand-checked update's tiny model (plain SGD: a parameter change is lr * gradient), with a logger."""

    def build(**kwargs) -> AD3:
        th.manual_seed(0)
        model = AD3(
            "MlpPolicy",
            gym.make("Pendulum-v1"),
            learning_rate=kwargs.pop("learning_rate", hand_check.learning_rate),
            tau=hand_check.tau,
            gamma=hand_check.gamma,
            batch_size=hand_check.batch_size,
            policy_kwargs=dict(net_arch=[5], weight_net_arch=[4], optimizer_class=th.optim.SGD, optimizer_kwargs={}),
            seed=0,
            device="cpu",
            **kwargs,
        )
        model.set_logger(configure(None, []))
        return model

    return build


@pytest.fixture
def feed_fixed_batches(make_batch):
    """``train`` samples the fixed minibatches ``make_batch(seed)`` in turn instead of the replay buffer."""

    def feed(model: AD3, seeds) -> None:
        batches = iter([make_batch(seed) for seed in seeds])
        model._sample_batch = lambda batch_size: next(batches)

    return feed


def record_update_policy(model: AD3) -> list[bool]:
    flags: list[bool] = []
    update = model.update

    def recording_update(data, update_policy=True):
        flags.append(update_policy)
        return update(data, update_policy)

    model.update = recording_update
    return flags


def parameters(module: th.nn.Module) -> list[th.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def test_policy_delay_schedule_in_train(sgd_model, feed_fixed_batches, hand_check):
    """With policy_delay = 3 the actor, the weight head and the targets move at updates 3, 6, 9, ...,
    counted over all train() calls; the critics at every update."""
    model = sgd_model(policy_delay=3)
    feed_fixed_batches(model, range(3, 12))
    flags = record_update_policy(model)
    actor, critic, weight_target = parameters(model.actor), parameters(model.critic), parameters(model.weight_target)
    model.train(gradient_steps=2, batch_size=hand_check.batch_size)
    assert flags == [False, False]
    assert all(th.equal(p, q) for p, q in zip(model.actor.parameters(), actor, strict=True))
    assert all(th.equal(p, q) for p, q in zip(model.weight_target.parameters(), weight_target, strict=True))
    assert not any(th.equal(p, q) for p, q in zip(model.critic.parameters(), critic, strict=True))
    assert "train/actor_loss" not in model.logger.name_to_value
    model.train(gradient_steps=5, batch_size=hand_check.batch_size)  # updates 3 to 7
    assert flags == [False, False, True, False, False, True, False]
    assert not any(th.equal(p, q) for p, q in zip(model.actor.parameters(), actor, strict=True))
    assert "train/actor_loss" in model.logger.name_to_value and model._n_updates == 7


def test_policy_delay_schedule_in_learn():
    """Through learn() (train_freq = 1: one train() call per env step), policy_delay = 2."""
    model = AD3(
        "MlpPolicy",
        "Pendulum-v1",
        policy_delay=2,
        learning_starts=30,
        batch_size=16,
        seed=0,
        device="cpu",
        policy_kwargs=dict(net_arch=[8], weight_net_arch=[4]),
    )
    flags = record_update_policy(model)
    model.learn(40)
    assert model._n_updates == len(flags) == 10
    assert flags == [n % 2 == 0 for n in range(1, 11)]


@pytest.fixture
def weight_step(sgd_model, feed_fixed_batches, hand_check):
    """One train() update from the same networks and minibatch: the change of every network, and the log."""

    def step(weight_learning_rate, progress_remaining: float = 1.0) -> tuple[list[th.Tensor], dict]:
        model = sgd_model(weight_learning_rate=weight_learning_rate)
        feed_fixed_batches(model, [3])
        model._current_progress_remaining = progress_remaining
        before = {name: parameters(getattr(model, name)) for name in ("actor", "critic", "weight")}
        model.train(gradient_steps=1, batch_size=hand_check.batch_size)
        change = {
            name: [p.detach() - q for p, q in zip(getattr(model, name).parameters(), old, strict=True)]
            for name, old in before.items()
        }
        return change, dict(model.logger.name_to_value)

    return step


def assert_scaled(change, reference, factor: float) -> None:
    """The weight head's step is ``factor`` times the reference's; the actor's and the critics' are equal."""
    for name in ("actor", "critic"):
        for p, q in zip(change[name], reference[name], strict=True):
            th.testing.assert_close(p, q, rtol=1e-6, atol=1e-9)
    for p, q in zip(change["weight"], reference["weight"], strict=True):
        th.testing.assert_close(p, factor * q, rtol=1e-3, atol=1e-7)  # float32 differences of the parameters
    assert any(q.abs().max() > 1e-4 for q in reference["weight"])  # a step to compare


def test_weight_learning_rate_value_and_default(weight_step, hand_check):
    default, log = weight_step(None)  # LR_lambda = learning_rate
    assert log["train/weight_learning_rate"] == pytest.approx(hand_check.learning_rate)
    tripled, log = weight_step(3 * hand_check.learning_rate)
    assert log["train/weight_learning_rate"] == pytest.approx(3 * hand_check.learning_rate)
    assert_scaled(tripled, default, 3.0)


@pytest.mark.parametrize("progress_remaining", [1.0, 0.25])
def test_weight_learning_rate_schedule(progress_remaining, weight_step, hand_check):
    """A schedule (a function of the progress remaining, from 1 to 0) is read at every train() call."""
    default, _ = weight_step(None, progress_remaining)
    scheduled, log = weight_step(lambda progress: 2 * hand_check.learning_rate * progress, progress_remaining)
    assert log["train/weight_learning_rate"] == pytest.approx(2 * hand_check.learning_rate * progress_remaining)
    assert_scaled(scheduled, default, 2 * progress_remaining)


def test_weight_learning_rate_schedule_through_learn():
    """Over learn(), the weight head's optimizer follows its own schedule, the actor's and critics' theirs."""
    model = AD3(
        "MlpPolicy",
        "Pendulum-v1",
        learning_rate=1e-3,
        weight_learning_rate=lambda p: 1e-2 * p,
        learning_starts=30,
        batch_size=16,
        seed=0,
        device="cpu",
        policy_kwargs=dict(net_arch=[8], weight_net_arch=[4]),
    )
    seen = []
    train = model.train

    def recording_train(gradient_steps, batch_size=100):
        train(gradient_steps, batch_size)
        seen.append(
            (
                model._current_progress_remaining,
                model.weight.optimizer.param_groups[0]["lr"],
                model.actor.optimizer.param_groups[0]["lr"],
            )
        )

    model.train = recording_train
    model.learn(50)
    progress, weight_lr, actor_lr = np.array(seen).T
    assert len(seen) == 20 and progress[0] > progress[-1]
    np.testing.assert_allclose(weight_lr, 1e-2 * progress, rtol=1e-12)
    np.testing.assert_allclose(actor_lr, 1e-3)
