"""The checks every algorithm shares (``sb3_ad3.common.checks``): hyperparameters, and the class of a loaded file."""

import numpy as np
import pytest
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.save_util import load_from_zip_file

from sb3_ad3 import AD3, UAD3, UDDPG, UTD3
from sb3_ad3.common.checks import check_hyperparameters

th.set_num_threads(1)

ALGORITHMS = (AD3, UAD3, UDDPG, UTD3)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(tau=1.5), "tau must lie in [0, 1], got 1.5"),
        (dict(tau=-0.01), "tau must lie in [0, 1], got -0.01"),
        (dict(gamma=1.01), "gamma must lie in [0, 1], got 1.01"),
        (dict(learning_rate=0.0), "learning_rate must be a positive number (or a schedule starting positive), got 0.0"),
        (dict(learning_rate=lambda _: float("nan")), "learning_rate must be a positive number"),
    ],
)
@pytest.mark.parametrize("algo", ALGORITHMS)
def test_every_algorithm_refuses_the_same_values_with_the_same_message(algo, kwargs, message):
    with pytest.raises(ValueError) as error:
        algo("MlpPolicy", "Pendulum-v1", **kwargs)
    assert str(error.value).startswith(message)


def test_check_hyperparameters_ranges():
    ok = dict(learning_rate=1e-3, tau=0.005, gamma=0.99)
    check_hyperparameters(**ok)  # the other arguments default to values that pass
    check_hyperparameters(**{**ok, "tau": 0.0, "gamma": 1.0, "learning_starts": 0})  # the ends of the ranges
    check_hyperparameters(**ok, target_policy_noise=0.2, target_noise_clip=0.5)
    for bad, name in [
        (dict(weight_learning_rate=-1.0), "weight_learning_rate"),
        (dict(buffer_size=0), "buffer_size"),
        (dict(learning_starts=-1), "learning_starts"),
        (dict(batch_size=0), "batch_size"),
        (dict(policy_delay=0), "policy_delay"),
        (dict(target_noise_clip=-0.5), "target_noise_clip"),
        (dict(target_policy_noise=0.2), "target_noise_clip=0 would clip the noise away"),
    ]:
        with pytest.raises(ValueError, match=name):
            check_hyperparameters(**ok, **bad)


# ----- a file is loaded by the class that saved it -----


def tiny(algo):
    kwargs = dict(buffer_size=10) if algo is AD3 else dict(n_samples=4)
    if algo in (AD3, UAD3):
        kwargs["policy_kwargs"] = dict(net_arch=[4], weight_net_arch=[4])
    else:
        kwargs["policy_kwargs"] = dict(net_arch=[4])
    return algo("MlpPolicy", "Pendulum-v1", device="cpu", seed=0, **kwargs)


#: the families: a data source (replay buffer or IID virtual agents) and a kind of networks (weight head or not)
FAMILY = {AD3: "replay, weight", UAD3: "virtual, weight", UDDPG: "virtual, td3", UTD3: "virtual, td3"}


@pytest.mark.parametrize("saver", ALGORITHMS)
@pytest.mark.parametrize("loader", ALGORITHMS)
def test_a_file_loads_into_its_family_and_is_refused_by_another(tmp_path, saver, loader):
    path = tmp_path / "model.zip"
    model = tiny(saver)
    model.save(path)
    assert load_from_zip_file(path)[0]["algorithm_name"] == saver.__name__
    if FAMILY[loader] == FAMILY[saver]:  # as SB3's DDPG and TD3 load each other's files
        loaded = loader.load(path, device="cpu")
        assert type(loaded) is loader
        if loader is saver:
            obs = np.zeros((2, 3), np.float32)
            actions = model.predict(obs, deterministic=True)[0]
            np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], actions)
        return
    with pytest.raises(ValueError, match=f"not.*{loader.__name__}") as error:
        loader.load(path, device="cpu")
    assert saver.__name__ in str(error.value)  # the file's class, named


@pytest.mark.parametrize("parent", [AD3, UAD3])
def test_a_subclass_loads_its_parents_file_and_back(tmp_path, parent):
    class Mine(parent):
        pass

    model = tiny(parent)
    model.save(tmp_path / "parent")
    loaded = Mine.load(tmp_path / "parent", device="cpu")
    assert type(loaded) is Mine
    obs = np.zeros((2, 3), np.float32)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    loaded.save(tmp_path / "child")
    assert type(parent.load(tmp_path / "child", device="cpu")) is parent


@pytest.mark.parametrize(
    "saver, loader, source",
    [
        (UAD3, AD3, "IID virtual agents"),
        (UDDPG, AD3, "IID virtual agents"),
        (AD3, UAD3, "a replay buffer"),
        (AD3, UTD3, "a replay buffer"),
    ],
)
def test_files_without_the_class_name_are_told_apart_by_their_data_source(tmp_path, saver, loader, source):
    """Files saved before the class name was stored: what their buffer class says."""
    model = tiny(saver)
    del model.algorithm_name
    model.save(tmp_path / "old")
    assert "algorithm_name" not in load_from_zip_file(tmp_path / "old.zip")[0]
    with pytest.raises(ValueError, match=f"saved by an algorithm (trained on|with) {source}.*not by {loader.__name__}"):
        loader.load(tmp_path / "old", device="cpu")
    assert type(saver.load(tmp_path / "old", device="cpu")) is saver  # the class that saved it still loads it


def test_sb3_td3_takes_an_ad3_files_actor_and_critics_through_td3_parameters(tmp_path):
    """SB3's TD3 has no place for the weight head's optimizer: its own load and set_parameters stop there (SB3's
    errors, which we cannot change); ``td3_parameters`` hands it the actor and critics."""
    from sb3_ad3 import td3_parameters

    ad3 = tiny(AD3)
    ad3.save(tmp_path / "ad3")
    with pytest.raises(KeyError, match=r"policy\.optimizer") as error:
        TD3.load(tmp_path / "ad3", device="cpu")
    assert "weight.optimizer" in str(error.value.__context__)
    td3 = TD3("MlpPolicy", "Pendulum-v1", buffer_size=10, policy_kwargs=dict(net_arch=[4]), device="cpu")
    with pytest.raises(ValueError, match=r"weight\.optimizer"):
        td3.set_parameters(str(tmp_path / "ad3.zip"), exact_match=False)
    td3.set_parameters(td3_parameters(tmp_path / "ad3.zip"))  # exact: every TD3 key, nothing else
    obs = np.zeros((2, 3), np.float32)
    np.testing.assert_array_equal(td3.predict(obs, deterministic=True)[0], ad3.predict(obs, deterministic=True)[0])
    for key, value in td3.critic.state_dict().items():
        assert th.equal(value, ad3.critic.state_dict()[key]), key
    with pytest.raises(ValueError, match="not a file of AD3's family"):
        td3.save(tmp_path / "td3")
        td3_parameters(tmp_path / "td3.zip")


def test_ad3_takes_a_td3_files_actor_and_critics_and_says_how(tmp_path):
    td3 = TD3("MlpPolicy", "Pendulum-v1", buffer_size=10, policy_kwargs=dict(net_arch=[4]), device="cpu")
    td3.save(tmp_path / "td3")
    with pytest.raises(ValueError, match=r"set_parameters\(path, exact_match=False\)") as error:
        AD3.load(tmp_path / "td3", device="cpu")
    assert "TD3Policy" in str(error.value) and "weight head keeps its initial values" in str(error.value)
    ad3 = tiny(AD3)
    head = {k: v.clone() for k, v in ad3.weight.state_dict().items()}
    ad3.set_parameters(str(tmp_path / "td3.zip"), exact_match=False)
    for key, value in td3.policy.state_dict().items():
        assert th.equal(ad3.policy.state_dict()[key], value), key
    assert all(th.equal(v, head[k]) for k, v in ad3.weight.state_dict().items())


def test_load_class_reads_both_path_forms_and_refuses_others():
    from sb3_ad3 import AD3, NoiseDecayCallback
    from sb3_ad3.common.utils import load_class

    assert load_class("sb3_ad3:AD3") is AD3 and load_class("sb3_ad3.NoiseDecayCallback") is NoiseDecayCallback
    assert load_class("sb3_ad3.common.utils:load_class") is load_class
    with pytest.raises(ValueError, match="class path"):
        load_class("AD3")


def test_atomic_writes_leave_the_old_file_when_writing_fails(tmp_path):
    from sb3_ad3.common.utils import atomic_open, write_csv_atomically

    path = tmp_path / "runs.csv"
    write_csv_atomically(path, [{"a": 1, "b": 2}], ["a", "b"])
    assert path.read_text().splitlines() == ["a,b", "1,2"]
    with pytest.raises(RuntimeError), atomic_open(path) as file:
        file.write("half a new fi")
        raise RuntimeError("killed while writing")
    assert path.read_text().splitlines() == ["a,b", "1,2"]  # as it was
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs.csv"]  # no temporary file left
