"""Our constructors keep their hosts' signatures: a positional argument means what it means to SB3's TD3/DDPG."""

import inspect

import gymnasium as gym
import pytest
from stable_baselines3 import DDPG, TD3

from sb3_ad3 import AD3, UAD3, UDDPG, UTD3

POSITIONAL = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)


def positional(cls) -> list[str]:
    return [name for name, p in inspect.signature(cls).parameters.items() if p.kind in POSITIONAL]


def keyword_only(cls) -> list[str]:
    return [name for name, p in inspect.signature(cls).parameters.items() if p.kind is inspect.Parameter.KEYWORD_ONLY]


@pytest.mark.parametrize("ours, host", [(AD3, TD3), (UAD3, TD3), (UTD3, TD3), (UDDPG, DDPG)])
def test_positional_parameters_are_a_prefix_of_the_hosts(ours, host):
    mine, theirs = positional(ours), positional(host)
    assert mine == theirs[: len(mine)], f"{ours.__name__}'s positional parameters {mine} differ from {host.__name__}'s"
    # and the defaults of the shared generic ones are the host's (what belongs to the algorithm may differ)
    own = {"policy_delay", "target_policy_noise", "target_noise_clip"} if ours in (AD3, UAD3) else set()
    for name in set(inspect.signature(ours).parameters) & set(inspect.signature(host).parameters) - own:
        default = inspect.signature(ours).parameters[name].default
        assert default == inspect.signature(host).parameters[name].default, (ours.__name__, name)


def test_ad3_takes_all_of_td3s_positional_parameters_and_its_own_by_keyword():
    assert positional(AD3) == positional(TD3)
    assert keyword_only(AD3) == [
        "weight_learning_rate",
        "sign_rule",
        "precision",
        "actor_objective",
        "fixed_weight",
    ]
    # the unbiased algorithms: everything after the learning rate (TD3's next is buffer_size, which they lack)
    for cls in (UAD3, UTD3, UDDPG):
        assert positional(cls) == ["policy", "env", "learning_rate"]
        assert "n_samples" in keyword_only(cls)


def test_positional_call_means_what_it_means_to_td3():
    args = ("MlpPolicy", "Pendulum-v1", 2e-3, 1000, 50, 16, 0.02, 0.95, 2, 3)
    ad3, td3 = AD3(*args, device="cpu"), TD3(*args, device="cpu")
    for name in ("learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "gradient_steps"):
        assert getattr(ad3, name) == getattr(td3, name), name
    assert ad3.train_freq == td3.train_freq and ad3.replay_buffer.buffer_size == 1000
    assert ad3.weight_learning_rate == 2e-3  # not the 1000


def test_unbiased_algorithms_refuse_a_positional_buffer_size():
    env = gym.make("Pendulum-v1")
    for cls in (UAD3, UTD3, UDDPG):
        with pytest.raises(TypeError, match="positional"):
            cls("MlpPolicy", env, 1e-3, 1000)
        model = cls("MlpPolicy", env, 2e-3, n_samples=8, device="cpu")
        assert model.learning_rate == 2e-3 and model.n_samples == model.batch_size == 8


def test_a_number_of_agents_in_the_learning_rate_slot_is_pointed_out():
    """``UAD3("MlpPolicy", env, 100)`` once meant 100 virtual agents; now 100 is the learning rate, and a warning at
    the user's line says how to pass ``n_samples``. A usual learning rate raises nothing."""
    import warnings

    env = gym.make("Pendulum-v1")
    for cls in (UAD3, UTD3, UDDPG):
        with pytest.warns(UserWarning, match=r"n_samples=100\)") as record:
            model = cls("MlpPolicy", env, 100, device="cpu")
        assert model.learning_rate == 100 and record[0].filename == __file__
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            cls("MlpPolicy", env, 0.5, n_samples=8, device="cpu")


@pytest.mark.parametrize("cls", [AD3, UAD3, UDDPG, UTD3])
def test_load_has_sb3s_signature(cls):
    """``load`` is SB3's own (``env``, ``device``, ``custom_objects``, ...), as the API pages render it."""
    assert cls.load.__func__ is TD3.load.__func__  # SB3's BaseAlgorithm.load, not a wrapper
    assert {"env", "device", "custom_objects", "print_system_info", "force_reset"} <= set(
        inspect.signature(cls.load).parameters
    )
