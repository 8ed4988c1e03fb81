"""Checkpoints continue a run exactly: a run killed with SIGKILL and resumed ends where an uninterrupted run ends."""

import json
import multiprocessing
import os
import random
import signal
import sys
import threading
import time
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch as th
from stable_baselines3 import DDPG, TD3
from stable_baselines3.common.callbacks import BaseCallback, CallbackList

from sb3_ad3 import AD3, UAD3, UDDPG, DecayingNormalActionNoise, NoiseDecayCallback
from sb3_ad3.common.callbacks import OverestimationCallback, ParallelEvalCallback
from sb3_ad3.common.checkpoint import (
    CheckpointError,
    TrainingCheckpointCallback,
    find_checkpoints,
    load_checkpoint,
    resume,
    save_checkpoint,
)
from sb3_ad3.envs import make_eval_env, make_train_env

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

th.set_num_threads(1)

UPDATES = 100  # of every run
EVERY = 30  # updates between checkpoints: at 30, 60, 90
EVAL_FREQ = 20  # evaluations at 20, ..., 100; the one at 60 is due when the checkpoint of 60 is taken
FORK = multiprocessing.get_context("fork") if "fork" in multiprocessing.get_all_start_methods() else None
needs_fork = pytest.mark.skipif(FORK is None, reason="kills a forked child with SIGKILL (POSIX)")


def _noise(env):
    return DecayingNormalActionNoise(sigma=0.3, decay=0.99, min_sigma=0.05, action_space=env.action_space)


def build(algo: str):
    """A tiny run: the model (seeded), and its callbacks built the same way every time."""
    # episodes of 40 steps: the runs cross episode ends (Monitor, TimeLimit and the env's generator)
    env = make_train_env("Pendulum-v1", max_episode_steps=40)
    common = dict(policy_kwargs=dict(net_arch=[16, 16]), seed=3, device="cpu", action_noise=_noise(env))
    extra: list[BaseCallback] = []
    if algo in ("uad3", "uddpg"):
        model = {"uad3": UAD3, "uddpg": UDDPG}[algo]("MlpPolicy", env, n_samples=16, **common)
        total = UPDATES * 16
    else:
        cls = {"ad3": AD3, "td3": TD3, "ddpg": DDPG}[algo]
        model = cls("MlpPolicy", env, learning_starts=30, batch_size=16, buffer_size=500, **common)
        total = 30 + UPDATES
        if algo in ("td3", "ddpg"):
            extra.append(NoiseDecayCallback())  # SB3's TD3 and DDPG as the paper's baselines
    evaluator = ParallelEvalCallback(
        lambda: make_eval_env("Pendulum-v1", max_episode_steps=20), eval_freq=EVAL_FREQ, n_eval_episodes=2, seed=11
    )
    bias = OverestimationCallback(eval_freq=EVAL_FREQ, n_states=32, seed=5, horizon_tol=0.05)
    return model, total, [*extra, evaluator, bias], {"evaluator": evaluator, "bias": bias}


def _signal(marker: Path, text: str) -> None:
    """Write the marker atomically: the waiting parent must never read it half written."""
    tmp = marker.with_name(marker.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, marker)


class _StopAt(BaseCallback):
    """Stops the process at update ``at`` (mid-iteration, after an env step) until the test kills it."""

    def __init__(self, at: int, marker: Path):
        super().__init__()
        self.at, self.marker = at, marker

    def _on_step(self) -> bool:
        if self.model._n_updates >= self.at:
            _signal(self.marker, str(self.model._n_updates))
            time.sleep(300)
        return True


def _child(algo: str, directory: str, at: int, marker: str) -> None:
    th.set_num_threads(1)
    model, total, callbacks, track = build(algo)
    keeper = TrainingCheckpointCallback(directory, every_updates=EVERY, keep=2, track=track)
    model.learn(total, callback=CallbackList([*callbacks, keeper, _StopAt(at, Path(marker))]))


def run_killed(algo: str, directory: Path, at: int) -> None:
    """The run in a child process, killed with a real SIGKILL at update ``at``."""
    marker = directory.parent / f"{algo}.stopped"
    process = FORK.Process(target=_child, args=(algo, str(directory), at, str(marker)))
    process.start()
    deadline = time.time() + 120
    while not marker.exists() and process.is_alive() and time.time() < deadline:
        time.sleep(0.01)
    assert marker.exists(), "the child did not reach the update to be killed at"
    os.kill(process.pid, signal.SIGKILL)
    process.join()
    assert process.exitcode == -signal.SIGKILL
    assert int(marker.read_text()) == at


def uninterrupted(algo: str):
    model, total, callbacks, track = build(algo)
    model.learn(total, callback=CallbackList(callbacks))
    return model, track


def _scramble_rngs() -> None:
    # the resumed run must not depend on the random states of the process it runs in
    np.random.seed(12345)
    th.manual_seed(999)
    random.seed(7)


def assert_same_run(model, track, reference, reference_track) -> None:
    assert model._n_updates == reference._n_updates == UPDATES
    assert model.num_timesteps == reference.num_timesteps
    state, expected = model.policy.state_dict(), reference.policy.state_dict()
    assert state.keys() == expected.keys()
    for key in expected:
        assert th.equal(state[key], expected[key]), f"{key} differs"
    for name in ("actor", "critic") + (("weight",) if hasattr(model, "weight") else ()):
        got, want = getattr(model, name).optimizer.state_dict(), getattr(reference, name).optimizer.state_dict()
        for index, values in want["state"].items():
            for key, value in values.items():
                assert th.equal(got["state"][index][key], value), f"{name} optimizer {key} differs"
    for name in ("evaluator", "bias"):
        assert len(reference_track[name].history) == UPDATES // EVAL_FREQ
        assert track[name].history == reference_track[name].history, f"{name} rows differ"
    assert model.action_noise.num_updates == reference.action_noise.num_updates


@needs_fork
@pytest.mark.parametrize("algo", ["ad3", "uad3", "td3", "ddpg", "uddpg"])
def test_killed_and_resumed_run_is_bit_identical(algo, tmp_path):
    at = random.Random(algo).randint(2 * EVERY + 1, 3 * EVERY - 1)  # between the 2nd and 3rd checkpoints
    directory = tmp_path / "checkpoints"
    run_killed(algo, directory, at)
    saved = find_checkpoints(directory)
    assert [p.name for p in saved] == ["checkpoint_000000030_updates.zip", "checkpoint_000000060_updates.zip"]
    reference, reference_track = uninterrupted(algo)
    _scramble_rngs()
    _, _, callbacks, track = build(algo)
    model = resume(directory, callback=callbacks, track=track)
    assert_same_run(model, track, reference, reference_track)


@needs_fork
def test_truncated_checkpoint_falls_back_to_the_previous_one(tmp_path):
    directory = tmp_path / "checkpoints"
    run_killed("ad3", directory, at=75)
    older, newest = find_checkpoints(directory)
    size = newest.stat().st_size
    with open(newest, "r+b") as file:
        file.truncate(size // 2)
    with pytest.raises(CheckpointError, match=newest.name):
        load_checkpoint(newest)
    reference, reference_track = uninterrupted("ad3")
    _scramble_rngs()
    _, _, callbacks, track = build("ad3")
    with pytest.warns(UserWarning, match=newest.name) as caught:
        model = resume(directory, callback=callbacks, track=track)
    assert any("falling back" in str(w.message) for w in caught)
    # the damaged file is kept aside, and the run from the checkpoint before it is still exact
    assert newest.with_name(newest.name + ".corrupt").stat().st_size == size // 2
    assert older.exists()
    assert_same_run(model, track, reference, reference_track)


def test_a_corrupt_member_is_detected_by_its_checksum(tmp_path):
    model, _, _, _ = build("td3")
    model.learn(40)
    path = save_checkpoint(model, tmp_path / "checkpoint_000000010_updates.zip")
    data = bytearray(path.read_bytes())
    start = data.find(b"manifest.json") - 200  # inside the members, before the manifest
    data[start] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match=path.name):
        load_checkpoint(path)
    with pytest.raises(CheckpointError, match="no usable checkpoint"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        load_checkpoint(tmp_path)


def test_resume_refuses_another_total_and_other_tracked_objects(tmp_path):
    model, total, callbacks, track = build("td3")
    keeper = TrainingCheckpointCallback(tmp_path, every_updates=EVERY, track=track)
    model.learn(30 + EVERY + 1, callback=CallbackList([*callbacks, keeper]))
    model, checkpoint = load_checkpoint(tmp_path)
    assert checkpoint.n_updates == EVERY and checkpoint.env_restored
    assert checkpoint.remaining_timesteps == 1
    with pytest.raises(CheckpointError, match="tracked objects differ"):
        checkpoint.restore({"evaluator": track["evaluator"]})
    _, _, callbacks, track = build("td3")
    keeper = TrainingCheckpointCallback(tmp_path, every_updates=EVERY, track=track, resume_from=checkpoint)
    with pytest.raises(CheckpointError, match="reset_num_timesteps=False"):
        model.learn(total, callback=CallbackList([*callbacks, keeper]), reset_num_timesteps=False)


class _Unpicklable(gym.Wrapper):
    """An env holding something that cannot be pickled (as a simulator's native handle)."""

    def __init__(self, env):
        super().__init__(env)
        self.lock = threading.Lock()


def test_an_env_that_cannot_be_pickled_is_left_out_and_the_run_continues_with_a_new_episode(tmp_path):
    def make_env():
        return _Unpicklable(make_train_env("Pendulum-v1", max_episode_steps=40))

    model = TD3(
        "MlpPolicy",
        make_env(),
        learning_starts=30,
        batch_size=16,
        buffer_size=500,
        policy_kwargs=dict(net_arch=[16, 16]),
        seed=3,
        device="cpu",
    )
    model.learn(30 + 25, callback=TrainingCheckpointCallback(tmp_path, every_updates=20))
    with pytest.raises(CheckpointError, match=r"holds no env .*could not be pickled.*pass env="):
        load_checkpoint(tmp_path)
    assert len(find_checkpoints(tmp_path)) == 1  # a usable checkpoint, not set aside as damaged
    model, checkpoint = load_checkpoint(tmp_path, env=make_env())
    assert not checkpoint.env_restored and "could not be pickled" in checkpoint.env_note
    assert model._last_obs is None and model.replay_buffer.size() == 50  # a new episode; the buffer as saved
    model.learn(checkpoint.remaining_timesteps, reset_num_timesteps=False)
    assert model._n_updates == 25 and model.num_timesteps == 55


def test_checkpoints_keep_the_newest_and_no_temporary_files(tmp_path):
    model, total, callbacks, track = build("uad3")
    keeper = TrainingCheckpointCallback(tmp_path, every_updates=20, keep=2, track=track)
    model.learn(total, callback=CallbackList([*callbacks, keeper]))
    # at 20, 40, 60, 80 (the last update, 100, ends the run: no rollout follows it); the two newest kept
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "checkpoint_000000060_updates.zip",
        "checkpoint_000000080_updates.zip",
    ]


@needs_fork
def test_runner_killed_mid_run_and_restarted_writes_the_same_csv(tmp_path):
    from benchmarks import run

    overrides = {"updates": {"Pendulum-v1": 300}, "eval_freq": 50}
    args = ("tiny", "ad3", "Pendulum-v1", 0)
    whole = tmp_path / "whole"
    run.execute(*args, str(whole), overrides, checkpoint_every=0)
    reference = pd.read_csv(run.run_path(whole, *args))

    out = tmp_path / "killed"
    marker = tmp_path / "runner.stopped"

    def child() -> None:
        # stop at the evaluation of update 250: the checkpoint of update 200 (rows 50-150) is on disk, and
        # the partial CSV holds rows up to 200
        original = ParallelEvalCallback._evaluate

        def evaluate(self, updates):
            if updates == 250:
                _signal(marker, "250")
                time.sleep(300)
            original(self, updates)

        ParallelEvalCallback._evaluate = evaluate
        run.execute(*args, str(out), overrides, checkpoint_every=100)

    process = FORK.Process(target=child)
    process.start()
    deadline = time.time() + 120
    while not marker.exists() and process.is_alive() and time.time() < deadline:
        time.sleep(0.01)
    assert marker.exists()
    os.kill(process.pid, signal.SIGKILL)
    process.join()
    path = run.run_path(out, *args)
    assert not path.exists()
    assert pd.read_csv(path.with_suffix(".partial.csv"))["update"].tolist() == [50, 100, 150, 200]
    assert [p.name for p in find_checkpoints(run.checkpoint_dir(path))][-1] == "checkpoint_000000200_updates.zip"

    # restarted (in this process): continues from update 200
    run.execute(*args, str(out), overrides, checkpoint_every=100)
    assert json.loads(path.with_suffix(".json").read_text())["resumed_from_updates"] == [200]
    result = pd.read_csv(path)
    assert result["update"].tolist() == [50, 100, 150, 200, 250, 300]
    columns = [c for c in reference.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(result[columns], reference[columns])
    assert not path.with_suffix(".partial.csv").exists() and not run.checkpoint_dir(path).exists()
