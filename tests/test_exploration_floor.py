"""The shipped exploration floor: one value per task for all algorithms; the noise never decays below it."""

import gymnasium as gym
import numpy as np
import pytest
import yaml

import sb3_ad3  # noqa: F401  (registers the envs)
from sb3_ad3.common.yaml_entry import decaying_noise, hyperparams_path

ALGORITHMS = ("ddpg", "td3", "ad3", "uad3", "uddpg")


def entries(algorithm):
    """The file's entries, each with its noise (the keyword arguments of its NoiseDecayCallback entry)."""
    with open(hyperparams_path(algorithm)) as file:
        table = yaml.safe_load(file)
    return {task: entry["callback"][0]["sb3_ad3.NoiseDecayCallback"] for task, entry in table.items()}


def test_every_algorithm_has_the_same_floor_on_a_task():
    tables = {algorithm: entries(algorithm) for algorithm in ALGORITHMS}
    tasks = set(tables["ad3"])
    assert len(tasks) == 19  # the 13 tasks, and the arm's six at both v0 and v1
    for task in tasks:
        floors = {algorithm: tables[algorithm][task]["min_std"] for algorithm in ALGORITHMS}
        assert len(set(floors.values())) == 1, f"{task}: {floors}"
        space = gym.make(task).action_space
        half_range = float((space.high[0] - space.low[0]) / 2)
        # 0.3 x the half-range on the mazes (measured there), 0.1 x elsewhere
        assert floors["ad3"] == pytest.approx((0.3 if "Maze" in task else 0.1) * half_range), task
        assert tables["ad3"][task]["std_units"] == "action"


@pytest.mark.parametrize("task", ["AD3/Maze1-v1", "Pendulum-v1"])
def test_the_decayed_std_stops_at_the_floor(task):
    entry = entries("uad3")[task]
    space = gym.make(task).action_space
    noise = decaying_noise(entry["std"], space, entry["std_units"], entry["decay"], entry["min_std"])
    noise.set_num_updates(4_000)  # 10 x 0.9995**4000 = 1.35 action units: above the floor, Table 1's schedule
    half_range = (space.high - space.low) / 2
    np.testing.assert_allclose(noise.sigma, entry["std"] / half_range * 0.9995**4_000)
    noise.set_num_updates(20_000)  # 10 x 0.9995**20000 = 4.5e-4: Table 1's schedule alone would be near zero
    # the noise is drawn in the policy's scaled units [-1, 1]: a floor of f x half-range is a std of f there
    floor = entry["min_std"] / half_range
    np.testing.assert_allclose(noise.sigma, floor)
    np.random.seed(0)
    draws = np.array([noise() for _ in range(20_000)])
    np.testing.assert_allclose(draws.std(axis=0), floor, rtol=0.05)
