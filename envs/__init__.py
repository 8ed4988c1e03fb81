"""The paper's environments, registered with gymnasium when ``sb3_ad3`` is imported.

``gym.make("AD3/Maze1-v1")`` etc. gives the training episode limit (Table 1's Max_EPS);
:func:`make_eval_env` gives the evaluation limit (Table 1's Runout). Every environment,
and gymnasium's Pendulum-v1 and MountainCarContinuous-v0, has a vectorised model for UAD3
and UDDPG: :func:`get_batched_model`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from . import gymnasium_models  # noqa: F401  (registers the models of Pendulum and MountainCarContinuous)
from .acrobot_continuous import AcrobotContinuousEnv, AcrobotContinuousModel
from .batched import (
    BatchedModel,
    KernelModel,
    NoBatchedModelError,
    UnsupportedWrapperError,
    WrappedBatchedModel,
    get_batched_model,
    register_batched_model,
)
from .cartpole_continuous import CartPoleContinuousEnv, CartPoleContinuousModel
from .gymnasium_models import ContinuousMountainCarModel, PendulumModel
from .maze import ContinuousMazeEnv, ContinuousMazeModel
from .maze_planner import MazeOptimum, maze_optimum
from .robot_arm import TUTORIAL_BOX_SIZE, RobotArmEnv, RobotArmModel

__all__ = [
    "ENV_IDS",
    "EVAL_MAX_EPISODE_STEPS",
    "TRAIN_MAX_EPISODE_STEPS",
    "TUTORIAL_BOX_SIZE",
    "AcrobotContinuousEnv",
    "AcrobotContinuousModel",
    "BatchedModel",
    "CartPoleContinuousEnv",
    "CartPoleContinuousModel",
    "ContinuousMazeEnv",
    "ContinuousMazeModel",
    "ContinuousMountainCarModel",
    "KernelModel",
    "MazeOptimum",
    "NoBatchedModelError",
    "PendulumModel",
    "RobotArmEnv",
    "RobotArmModel",
    "UnsupportedWrapperError",
    "WrappedBatchedModel",
    "get_batched_model",
    "make_eval_env",
    "make_train_env",
    "maze_optimum",
    "register_batched_model",
]

# Table 1: (Max_EPS, Runout) = (steps per training episode, steps per evaluation episode)
_MAZE, _ARM, _CARTPOLE, _ACROBOT_MOUNTAINCAR, _PENDULUM = (500, 100), (200, 100), (500, 1000), (500, 500), (200, 100)

# id -> (entry point, constructor kwargs, (Max_EPS, Runout))
_OUR_ENVS: dict[str, tuple[str, dict[str, Any], tuple[int, int]]] = {
    **{f"AD3/Maze{k}-v1": ("sb3_ad3.envs.maze:ContinuousMazeEnv", {"lines": k}, _MAZE) for k in (1, 2, 3)},
    **{f"AD3/RobotArm{k}-v0": ("sb3_ad3.envs.robot_arm:RobotArmEnv", {"sections": k}, _ARM) for k in range(2, 8)},
    # v1: the goal box of the public robot-arm tutorial whose Table 1 column this is (side 0.2 of the reach);
    # v0 keeps our first, unsourced 0.1
    **{
        f"AD3/RobotArm{k}-v1": (
            "sb3_ad3.envs.robot_arm:RobotArmEnv",
            {"sections": k, "box_size": TUTORIAL_BOX_SIZE},
            _ARM,
        )
        for k in range(2, 8)
    },
    "AD3/CartPoleContinuous-v0": ("sb3_ad3.envs.cartpole_continuous:CartPoleContinuousEnv", {}, _CARTPOLE),
    "AD3/AcrobotContinuous-v0": ("sb3_ad3.envs.acrobot_continuous:AcrobotContinuousEnv", {}, _ACROBOT_MOUNTAINCAR),
}
_GYMNASIUM_ENVS = {"Pendulum-v1": _PENDULUM, "MountainCarContinuous-v0": _ACROBOT_MOUNTAINCAR}

#: this package's ids, in the paper's order
ENV_IDS: tuple[str, ...] = tuple(_OUR_ENVS)
#: Table 1's Max_EPS: the TimeLimit of training episodes, per id
TRAIN_MAX_EPISODE_STEPS: dict[str, int] = {
    **{env_id: limits[0] for env_id, (_, _, limits) in _OUR_ENVS.items()},
    **{env_id: limits[0] for env_id, limits in _GYMNASIUM_ENVS.items()},
}
#: Table 1's Runout: the TimeLimit of evaluation episodes, per id
EVAL_MAX_EPISODE_STEPS: dict[str, int] = {
    **{env_id: limits[1] for env_id, (_, _, limits) in _OUR_ENVS.items()},
    **{env_id: limits[1] for env_id, limits in _GYMNASIUM_ENVS.items()},
}

for _env_id, (_entry_point, _kwargs, (_max_eps, _)) in _OUR_ENVS.items():
    if _env_id not in gym.registry:
        gym.register(id=_env_id, entry_point=_entry_point, kwargs=_kwargs, max_episode_steps=_max_eps)
del _env_id, _entry_point, _kwargs, _max_eps


def _limit(table: dict[str, int], env_id: str, kind: str) -> int:
    try:
        return table[env_id]
    except KeyError:
        raise ValueError(f"no {kind} episode limit for {env_id!r}; Table 1 covers {sorted(table)}") from None


def make_train_env(env_id: str, **kwargs: Any) -> gym.Env:
    """``gym.make(env_id, max_episode_steps=Max_EPS, **kwargs)``: a training env with Table 1's limit.

    Our ids are registered with Max_EPS already; this matters for MountainCarContinuous-v0,
    which gymnasium registers with 999 steps (Table 1: 500).
    """
    kwargs.setdefault("max_episode_steps", _limit(TRAIN_MAX_EPISODE_STEPS, env_id, "training"))
    return gym.make(env_id, **kwargs)


def make_eval_env(env_id: str, **kwargs: Any) -> gym.Env:
    """``gym.make(env_id, max_episode_steps=Runout, **kwargs)``: an evaluation env with Table 1's limit."""
    kwargs.setdefault("max_episode_steps", _limit(EVAL_MAX_EPISODE_STEPS, env_id, "evaluation"))
    return gym.make(env_id, **kwargs)
