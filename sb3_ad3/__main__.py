"""The main job: train an agent, evaluate it, save it.

python -m sb3_ad3                      # AD3 on Pendulum-v1, progress bar, mean return, saved model
python -m sb3_ad3 --env AD3/Maze1-v1   # any env with a continuous (Box) action space; saved as ad3_AD3-Maze1-v1.zip
python -m sb3_ad3 --timesteps 20000 --seed 1 --save-path models/ad3_pendulum
sb3-ad3 --help                         # the same, as a console script
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise

from sb3_ad3 import AD3, __version__

#: the published documentation (a wheel's user has no docs/ folder); ``sb3-ad3-zoo`` prints it too
DOCS_URL = "https://github.com/sb3-ad3/sb3-ad3/blob/main/docs"

# RL-Zoo's tuned TD3 settings for Pendulum-v1 (gamma 0.98, Gaussian noise 0.1, lr 1e-3), with
# learning starting after 1,000 steps instead of 10,000 so that a short run shows learning, and
# Table 1's tau 0.01 and batch 200 (where RL-Zoo keeps TD3's 0.005 and 256).
PENDULUM_DEMO = dict(
    gamma=0.98,
    tau=0.01,
    batch_size=200,
    buffer_size=200_000,
    learning_starts=1_000,
    learning_rate=1e-3,
    train_freq=1,
    gradient_steps=1,
    policy_kwargs=dict(net_arch=[256, 256]),
)


def versions() -> str:
    """This package's version and those of the libraries it runs on (what a bug report needs)."""
    from importlib import metadata

    found = []
    for name in ("stable-baselines3", "torch", "rl_zoo3"):
        try:
            found.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            found.append(f"{name} not installed")
    return f"sb3-ad3 {__version__} ({', '.join(found)})"


def default_save_path(env_id: str) -> str:
    """``ad3_<env id>``, a file name in the current folder (an id's ``/`` becomes ``-``, as RL-Zoo names runs)."""
    return "ad3_" + env_id.replace("/", "-")


def main(argv: list[str] | None = None) -> None:
    # "python -m sb3_ad3" rather than argparse's "__main__.py"; the console script keeps its own name
    prog = "python -m sb3_ad3" if os.path.basename(sys.argv[0]) == "__main__.py" else None
    parser = argparse.ArgumentParser(
        prog=prog,
        description=__doc__,
        epilog=f"Documentation: {DOCS_URL}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=versions())
    parser.add_argument("--env", default="Pendulum-v1", help="gymnasium id (default: Pendulum-v1)")
    parser.add_argument("--timesteps", type=int, default=12_000, help="training steps (default: 12000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sign-rule", choices=["text", "proof"], default="text")
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument(
        "--save-path",
        default=None,
        help="where the model is saved (.zip added; default: ad3_<env id>, '/' replaced by '-', e.g. ad3_Pendulum-v1)",
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads; 1 (default) is the fastest for these small networks on a CPU",
    )
    parser.add_argument("--no-progress-bar", action="store_true")
    args = parser.parse_args(argv)

    th.set_num_threads(args.threads)
    env = gym.make(args.env)
    if not isinstance(env.action_space, gym.spaces.Box):
        env.close()
        parser.error(
            f"--env {args.env} has the action space {env.action_space}: AD3 needs a continuous (Box) action space, "
            "e.g. Pendulum-v1, MountainCarContinuous-v0 or one of the paper's AD3/... tasks"
        )
    save_path = args.save_path if args.save_path is not None else default_save_path(args.env)
    action_dim = env.action_space.shape[0]
    model = AD3(
        "MlpPolicy",
        env,
        action_noise=NormalActionNoise(np.zeros(action_dim), 0.1 * np.ones(action_dim)),
        sign_rule=args.sign_rule,
        seed=args.seed,
        verbose=0,
        **PENDULUM_DEMO,  # type: ignore[arg-type]
    )
    print(f"Training AD3 on {args.env} for {args.timesteps} steps ({args.threads} torch thread(s), seed {args.seed})")
    start = time.perf_counter()
    progress_bar = not args.no_progress_bar
    if progress_bar and not all(importlib.util.find_spec(name) for name in ("tqdm", "rich")):
        print("(no progress bar: install tqdm and rich, e.g. pip install 'sb3-ad3[progress]')")
        progress_bar = False
    # No log dumps during training: the logged sign frequency then covers every update of the run
    model.learn(args.timesteps, progress_bar=progress_bar, log_interval=None)  # type: ignore[arg-type]
    elapsed = time.perf_counter() - start
    logged = model.logger.name_to_value
    eval_env = Monitor(gym.make(args.env))
    eval_env.reset(seed=args.seed + 1000)
    mean_return, std_return = evaluate_policy(model, eval_env, n_eval_episodes=args.eval_episodes)
    limit = eval_env.spec.max_episode_steps if eval_env.spec is not None else None
    episodes = f"episodes of at most {limit} steps (the env's own limit)" if limit else "episodes (no step limit)"
    model.save(save_path)
    path = os.path.abspath(save_path if save_path.endswith(".zip") else save_path + ".zip")
    print(f"Trained in {elapsed:.0f} s ({model._n_updates / max(elapsed, 1e-9):.0f} updates/s)")
    if "train/sign_positive_frac" in logged:
        # lambda(s) of the final weight head over (up to) 10,000 states of the replay buffer
        states = model.replay_buffer.sample(min(10_000, model.replay_buffer.size())).observations  # type: ignore[union-attr]
        with th.no_grad():
            weight = model.weight(states)
        print(
            f"Weight lambda(s) at the end (the actor ascends (1 - lambda) Q1 + lambda Q2 [eq. 6]), over "
            f"{len(weight)} replay states: mean {weight.mean():.3f}, std {weight.std():.3f}"
        )
        print(
            f"In {100 * logged['train/sign_positive_frac']:.1f}% of all {model._n_updates} updates the weight moved "
            "towards the smaller critic (the pessimistic choice, as TD3's min), in the rest towards the larger "
            "[Sign = +1 in eq. 8]"
        )
    print(f"Mean return over {args.eval_episodes} {episodes}: {mean_return:.1f} +/- {std_return:.1f}")
    print(f"Model saved to {path}")


if __name__ == "__main__":
    main()
