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


@pytest.mark.parametrize("saver", ALGORITHMS)
@pytest.mark.parametrize("loader", ALGORITHMS)
def test_a_file_of_another_class_is_refused_naming_both(tmp_path, saver, loader):
    path = tmp_path / "model.zip"
    model = tiny(saver)
    model.save(path)
    assert load_from_zip_file(path)[0]["algorithm_name"] == saver.__name__
    if loader is saver:
        loaded = loader.load(path, device="cpu")
        assert type(loaded) is saver and loaded.algorithm_name == saver.__name__
        obs = np.zeros((2, 3), np.float32)
        actions = model.predict(obs, deterministic=True)[0]
        np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], actions)
        return
    with pytest.raises(ValueError) as error:
        loader.load(path, device="cpu")
    assert str(error.value).startswith(
        f"This model was saved by {saver.__name__}, not {loader.__name__}: load it with {saver.__name__}.load"
    )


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


def test_sb3_td3_cannot_load_an_ad3_file(tmp_path):
    """What AD3.load's docstring says: SB3's TD3 has no place for the weight head's optimizer, and its error
    is the bare KeyError of its DQN patch, raised while handling the one that names the weight."""
    tiny(AD3).save(tmp_path / "ad3")
    with pytest.raises(KeyError, match=r"policy\.optimizer") as error:
        TD3.load(tmp_path / "ad3", device="cpu")
    assert "weight.optimizer" in str(error.value.__context__)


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
