"""Before ``sb3-ad3-zoo train`` hands over to RL-Zoo: what the run does (:class:`RunSize`) and, from a timed
probe on a model built from the same entry, how long it takes on this machine (:func:`probe_rates`)."""

from __future__ import annotations

import argparse
import dataclasses
import io
import time
from typing import Any

from sb3_ad3.common.yaml_entry import build_model, learns_from_virtual_agents
from sb3_ad3.envs import EVAL_MAX_EPISODE_STEPS

#: a run of at most this many updates and 50 times as many evaluation steps is not probed
SHORT_RUN_UPDATES = 1000


def format_duration(seconds: float) -> str:
    if seconds < 5400:
        return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h" if seconds < 2 * 86400 else f"{seconds / 86400:.1f} days"


@dataclasses.dataclass(frozen=True)
class RunSize:
    """What one run does, counted before it starts: env steps filling the replay memory (``warmup_steps``),
    env steps or iterations (``n_samples`` virtual agents each) with an update, evaluations and their length."""

    timesteps: int
    warmup_steps: int
    update_steps: int
    updates: int
    evaluations: int
    eval_episodes: int
    eval_episode_steps: int | None
    train_episode_steps: int | None
    n_samples: int | None = None

    @property
    def max_eval_steps(self) -> int:
        return self.evaluations * self.eval_episodes * (self.eval_episode_steps or 0)

    def describe(self) -> str:
        text = f"{self.timesteps:,} timesteps = "
        if self.n_samples is not None:
            text += f"{self.updates:,} iterations of {self.n_samples} virtual agents, one update each"
        else:
            text += (
                f"{self.warmup_steps:,} steps filling the replay memory (learning_starts) + {self.update_steps:,} "
                f"steps with {self.updates:,} updates; training episodes of at most {self.train_episode_steps} steps"
            )
        if self.evaluations == 0:
            return f"{text}; no evaluation"
        return (
            f"{text}; {self.evaluations:,} evaluation(s) x {self.eval_episodes} episodes of at most "
            f"{self.eval_episode_steps} steps (up to {self.max_eval_steps:,} evaluation steps)"
        )


def run_size(model: Any, n_timesteps: int, eval_freq: int, eval_episodes: int, eval_limit: Any, limit: Any) -> RunSize:
    """The size of ``model.learn(n_timesteps)`` with an evaluation every ``eval_freq`` callback calls (what
    SB3's ``EvalCallback`` counts: env steps per env, or iterations of the virtual agents)."""
    if learns_from_virtual_agents(model):
        iterations = -(-n_timesteps // model.n_samples)  # learn() runs whole iterations
        calls, warmup, update_steps, updates = iterations, 0, iterations, iterations
    else:
        n_envs = max(int(model.n_envs), 1)
        calls, warmup = -(-n_timesteps // n_envs), min(n_timesteps, int(model.learning_starts))
        update_steps, frequency = n_timesteps - warmup, max(int(model.train_freq.frequency), 1)
        gradient_steps = int(model.gradient_steps)
        rollouts = update_steps // (frequency * n_envs)  # ("episode" units: counted as steps, an estimate)
        updates = rollouts * (gradient_steps if gradient_steps > 0 else frequency * n_envs)
    evaluations = calls // eval_freq if eval_freq > 0 else 0
    n_samples = model.n_samples if learns_from_virtual_agents(model) else None
    return RunSize(n_timesteps, warmup, update_steps, updates, evaluations, eval_episodes, eval_limit, limit, n_samples)


def probe_rates(model: Any, env: Any, eval_env: Any, seconds: float = 2.0) -> tuple[float, float, float]:
    """Seconds per warm-up step, per step (or iteration) with its update, and per evaluation step, timed on a
    copy of ``model`` (saved and loaded, on ``env``) for about ``seconds``, and one episode on ``eval_env``."""
    from stable_baselines3.common.evaluation import evaluate_policy

    buffer = io.BytesIO()
    model.save(buffer)
    buffer.seek(0)
    virtual = learns_from_virtual_agents(model)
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
    _, lengths = evaluate_policy(probe, eval_env, n_eval_episodes=1, return_episode_rewards=True)
    return warmup_step, update_step, (time.perf_counter() - start) / max(int(sum(lengths)), 1)  # type: ignore[arg-type]


def announce(options: argparse.Namespace, algorithm: type, entry: dict[str, Any], seconds: float = 2.0) -> None:
    """Print the run's size, a warning if it makes no update, the paper's evaluation flags on its tasks, and
    (unless the run is short) its estimated duration. ``options``: the command line's (RL-Zoo's rules: an
    ``--env-kwargs`` replaces the entry's ``env_kwargs``; the eval env gets ``--eval-env-kwargs``, else
    ``--env-kwargs``, else none). A failure here is a warning: RL-Zoo reports what is wrong with the run."""
    import gymnasium as gym
    import torch as th
    from stable_baselines3.common.monitor import Monitor

    from sb3_ad3.zoo.cli import parse_value

    def kwargs(items: list[str] | None) -> dict[str, Any]:
        return dict(parse_value("--env-kwargs", item) for item in items or [])

    made: list[Any] = []
    try:
        made.append(gym.make(options.env, **(kwargs(options.env_kwargs) or dict(entry.get("env_kwargs") or {}))))
        eval_kwargs = kwargs(options.eval_env_kwargs) or kwargs(options.env_kwargs)
        made.append(Monitor(gym.make(options.env, **eval_kwargs)))  # as RL-Zoo's eval env
        env, eval_env = made
        n_timesteps = options.n_timesteps if options.n_timesteps > 0 else int(entry["n_timesteps"])
        model, _ = build_model(algorithm, entry, env, verbose=0, device="auto")
        eval_freq = max(options.eval_freq // int(entry.get("n_envs", 1)), 1) if options.eval_freq > 0 else 0
        limits = [getattr(each.spec, "max_episode_steps", None) for each in (eval_env, env)]
        size = run_size(model, n_timesteps, eval_freq, options.eval_episodes, *limits)
        print(f"Run size: {size.describe()}")
        if size.updates == 0:
            print(f"Warning: this run makes no gradient update (learning_starts {model.learning_starts}): pass a "
                  f"larger -n, or e.g. -params learning_starts:{max(n_timesteps // 10, 1)}")  # fmt: skip
        runout = EVAL_MAX_EPISODE_STEPS.get(options.env)
        if runout is not None and (eval_freq, options.eval_episodes, limits[0]) != (500, 100, runout):
            print(f"The paper's evaluation protocol: --eval-freq 500 --eval-episodes 100 --eval-env-kwargs "
                  f"max_episode_steps:{runout}")  # fmt: skip
        if size.updates <= SHORT_RUN_UPDATES and size.max_eval_steps <= 50 * SHORT_RUN_UPDATES:
            print("A short run: no duration estimate")
            return
        warmup, update, evaluation = probe_rates(model, env, eval_env, seconds)
        training = size.warmup_steps * warmup + size.update_steps * update
        most = size.max_eval_steps * evaluation
        per = "iteration" if size.n_samples is not None else "step with an update"
        print(
            f"Estimated duration: about {format_duration(training + most)}: training {format_duration(training)}"
            + (f", evaluation at most {format_duration(most)}" if size.evaluations else "")
            + f" ({1000 * update:.2f} ms per {per}), here with {th.get_num_threads()} torch thread(s), from a timed "
            "probe",
            flush=True,
        )
    except Exception as error:  # an estimate must not stop the run
        print(f"Warning: no estimate of the run's size and duration ({type(error).__name__}: {error})")
    finally:
        for each in made:
            each.close()
