"""Before a run: what it does (:class:`RunSize`) and, from a timed probe on a copy of its model, how long
it takes on this machine (:class:`Rates`)."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import random
import time
from collections.abc import Iterator
from typing import Any, cast

import numpy as np
import torch as th

from sb3_ad3.common.yaml_entry import is_unbiased


def format_duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


@dataclasses.dataclass(frozen=True)
class RunSize:
    """What one ``train`` run (or one Optuna trial) does, counted before it starts."""

    #: timesteps of this ``learn`` call (a resumed run: the remaining ones)
    timesteps: int
    #: env steps before learning starts (replay-buffer algorithms), without an update
    warmup_steps: int
    #: env steps (replay-buffer algorithms) or iterations (virtual agents) that end with an update
    update_steps: int
    updates: int
    evaluations: int
    eval_episodes: int
    #: the eval env's episode limit; an episode may end sooner
    eval_episode_steps: int | None
    train_episode_steps: int | None
    #: virtual agents per iteration (UAD3, UDDPG, UTD3), else None
    n_samples: int | None = None
    #: a resumed run: the timesteps and updates done before this call
    done_timesteps: int = 0
    done_updates: int = 0

    @property
    def max_eval_steps(self) -> int:
        return self.evaluations * self.eval_episodes * (self.eval_episode_steps or 0)

    def describe(self) -> str:
        if self.n_samples is not None:
            training = (
                f"{self.timesteps:,} timesteps = {self.updates:,} iterations of {self.n_samples} virtual agents, "
                "one update each (no training episodes)"
            )
        else:
            limit = self.train_episode_steps
            episodes = f"; training episodes of at most {limit} steps" if limit else ""
            training = (
                f"{self.timesteps:,} timesteps = {self.warmup_steps:,} steps filling the replay memory "
                f"(learning_starts) + {self.update_steps:,} steps with {self.updates:,} updates{episodes}"
            )
        if self.done_timesteps:
            training = (
                f"resumed at timestep {self.done_timesteps:,} of {self.done_timesteps + self.timesteps:,} "
                f"({self.done_updates:,} updates done); the remaining {training}"
            )
        if self.evaluations == 0:
            return f"{training}; no evaluation"
        length = f"at most {self.eval_episode_steps} steps" if self.eval_episode_steps else "no step limit"
        return (
            f"{training}; {self.evaluations:,} evaluation{'s' if self.evaluations != 1 else ''} x "
            f"{self.eval_episodes} episodes of {length} "
            f"(up to {self.max_eval_steps:,} evaluation steps)"
        )


def run_size(
    model: Any,
    n_timesteps: int,
    eval_freq: int,
    eval_episodes: int,
    eval_episode_steps: int | None,
    train_episode_steps: int | None = None,
    done_timesteps: int = 0,
) -> RunSize:
    """The size of ``model.learn(n_timesteps)`` with an evaluation every ``eval_freq`` callback calls
    (what SB3's ``EvalCallback`` counts: env steps per env, or iterations of the virtual agents).
    ``done_timesteps``: a resumed run's timesteps so far (``learn(..., reset_num_timesteps=False)``
    continues from them: the warm-up already done, the evaluations on the run's schedule)."""
    done = int(done_timesteps)
    if is_unbiased(model):
        iterations = -(-n_timesteps // model.n_samples)  # learn() runs whole iterations
        calls, warmup, update_steps, updates = iterations, 0, iterations, iterations
        done_calls = done // model.n_samples
        n_samples: int | None = model.n_samples
    else:
        n_envs = max(int(model.n_envs), 1)
        calls, done_calls = -(-n_timesteps // n_envs), done // n_envs
        warmup = min(n_timesteps, max(int(model.learning_starts) - done, 0))
        update_steps = n_timesteps - warmup
        frequency = max(int(model.train_freq.frequency), 1)
        gradient_steps = int(model.gradient_steps)
        rollouts = update_steps // (frequency * n_envs)  # ("episode" units: counted as steps, an estimate)
        updates = rollouts * (gradient_steps if gradient_steps > 0 else frequency * n_envs)
        n_samples = None
    evaluations = (done_calls + calls) // eval_freq - done_calls // eval_freq if eval_freq > 0 else 0
    return RunSize(
        n_timesteps,
        warmup,
        update_steps,
        updates,
        evaluations,
        eval_episodes,
        eval_episode_steps,
        train_episode_steps,
        n_samples,
        done,
        int(getattr(model, "_n_updates", 0)) if done else 0,
    )


@dataclasses.dataclass(frozen=True)
class Rates:
    """Seconds per warm-up step, per step (or iteration) with its update, and per evaluation step."""

    warmup_step: float
    update_step: float
    eval_step: float

    def estimate(self, size: RunSize) -> tuple[float, float]:
        """(training seconds, evaluation seconds at most)."""
        training = size.warmup_steps * self.warmup_step + size.update_steps * self.update_step
        return training, size.max_eval_steps * self.eval_step

    def describe(self, size: RunSize) -> str:
        training, evaluation = self.estimate(size)
        per = "iteration" if size.n_samples is not None else "step with an update"
        text = f"about {format_duration(training + evaluation)}: training {format_duration(training)}"
        if size.evaluations:
            text += f", evaluation at most {format_duration(evaluation)}"
        return f"{text} ({1000 * self.update_step:.2f} ms per {per}, {1e6 * self.eval_step:.0f} us per evaluation step)"


@contextlib.contextmanager
def preserved_random_state() -> Iterator[None]:
    """Leaves Python's, NumPy's and torch's global generators as they were: a probe does not change the run."""
    states = (random.getstate(), np.random.get_state(), th.get_rng_state())
    cuda = th.cuda.get_rng_state_all() if th.cuda.is_available() else None
    try:
        yield
    finally:
        random.setstate(states[0])
        np.random.set_state(states[1])
        th.set_rng_state(states[2])
        if cuda is not None:
            th.cuda.set_rng_state_all(cuda)


def probe_rates(model: Any, env: Any, eval_env: Any, seconds: float = 2.0) -> Rates:
    """Time a copy of ``model`` (saved and loaded, on ``env``): some steps filling its replay memory, steps
    (or iterations) with updates for about ``seconds``, and one evaluation episode on ``eval_env``.
    The model, its env and the global random generators are left as they were."""
    from stable_baselines3.common.evaluation import evaluate_policy

    with preserved_random_state():
        buffer = io.BytesIO()
        model.save(buffer)
        buffer.seek(0)
        virtual = is_unbiased(model)
        warmup = 0 if virtual else max(int(model.batch_size), 100)
        overrides: dict[str, Any] = {} if virtual else {"buffer_size": warmup + 2000, "learning_starts": warmup}
        probe = type(model).load(buffer, env=env, device=model.device, verbose=0, tensorboard_log=None, **overrides)
        chunk = probe.n_samples * 5 if virtual else 50
        start = time.perf_counter()
        probe.learn(warmup if warmup else chunk, log_interval=None)  # setup costs included here
        warmup_step = (time.perf_counter() - start) / warmup if warmup else 0.0
        counted, start = 0, time.perf_counter()
        while counted < 2 * chunk or (time.perf_counter() - start < seconds and counted < 100 * chunk):
            probe.learn(chunk, reset_num_timesteps=False, log_interval=None)
            counted += chunk
        update_step = (time.perf_counter() - start) / (counted // probe.n_samples if virtual else counted)
        start = time.perf_counter()
        episodes = evaluate_policy(probe, eval_env, n_eval_episodes=1, return_episode_rewards=True)
        lengths = cast("tuple[list[float], list[int]]", episodes)[1]  # return_episode_rewards: the lists
        eval_step = (time.perf_counter() - start) / max(int(sum(lengths)), 1)
    return Rates(warmup_step, update_step, eval_step)


def episode_limit(vec_env: Any) -> int | None:
    """The ``max_episode_steps`` of a VecEnv's first env (None without a limit)."""
    spec = vec_env.get_attr("spec")[0]
    return getattr(spec, "max_episode_steps", None)
