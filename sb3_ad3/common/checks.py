"""Checks shared by AD3, UAD3, UDDPG and UTD3: hyperparameters and action spaces before anything is built, and
the family of a model being loaded.

Each algorithm passes what it has; the arguments it does not take keep harmless values (a
replay-buffer size of 1, no policy delay, no target noise), so one function gives every
algorithm the same ranges and the same messages.
"""

from __future__ import annotations

import inspect
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import stable_baselines3
from gymnasium import spaces
from stable_baselines3.common.base_class import maybe_make_env
from stable_baselines3.common.type_aliases import Schedule

__all__ = [
    "NetworkMismatchError",
    "UnsupportedActionSpaceError",
    "check_family",
    "check_hyperparameters",
    "continuous_action_env",
    "warn_user",
]

#: folders of the library code a warning should not point at: this package, its environments (installed as
#: ``sb3_ad3.envs`` from their own folder) and Stable-Baselines3
_LIBRARY_FOLDERS = tuple(
    str(folder) + "/"
    for folder in (
        Path(__file__).resolve().parents[1],
        Path(__file__).resolve().parents[2] / "envs",
        Path(stable_baselines3.__file__).resolve().parent,
    )
)


def warn_user(message: str, category: type[Warning] = UserWarning) -> None:
    """``warnings.warn`` pointing at the first line outside the library: the user's own (an ``AD3(...)`` call, an
    ``AD3.load``). No constant ``stacklevel`` does that: the same warning is raised at different depths (``AD3(...)``,
    ``UAD3(...)`` through the virtual agents' constructor, ``AD3.load`` through SB3's). Python 3.12+ has
    ``skip_file_prefixes`` for it; on 3.11 the ``stacklevel`` is counted over the frames of library files."""
    if sys.version_info >= (3, 12):
        warnings.warn(message, category, skip_file_prefixes=_LIBRARY_FOLDERS)
        return
    frame, level = inspect.currentframe(), 1
    while frame is not None and frame.f_back is not None and frame.f_code.co_filename.startswith(_LIBRARY_FOLDERS):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, category, stacklevel=level)


class UnsupportedActionSpaceError(ValueError, AssertionError):
    """An algorithm of this package given an env whose actions are not continuous (a ``ValueError``; also an
    ``AssertionError``, what Stable-Baselines3 raises for the same mistake)."""


class NetworkMismatchError(ValueError, RuntimeError):
    """A file's (or dict's) tensors that do not fit the model's networks (a ``ValueError``; also the
    ``RuntimeError`` that torch's ``load_state_dict`` raises, so that SB3's ``load`` passes it on unchanged)."""


def continuous_action_env(algorithm: str, env: Any, verbose: int = 0) -> Any:
    """``env`` (made from its id with SB3's ``maybe_make_env``, as SB3 would make it), refused with an error that says
    what is needed unless its actions are continuous (a ``Box``). ``None`` (a model being loaded) passes."""
    env = maybe_make_env(env, verbose)
    space = getattr(env, "action_space", None)
    if space is not None and not isinstance(space, spaces.Box):
        raise UnsupportedActionSpaceError(
            f"{algorithm} needs a continuous (Box) action space, as TD3 and DDPG do; this env's is {space}. For "
            "discrete actions use an algorithm made for them (e.g. SB3's DQN or PPO)."
        )
    return env


def check_hyperparameters(
    *,
    learning_rate: float | Schedule,
    tau: float,
    gamma: float,
    weight_learning_rate: float | Schedule | None = None,
    buffer_size: int = 1,
    learning_starts: int = 0,
    batch_size: int = 1,
    policy_delay: int = 1,
    target_policy_noise: float = 0.0,
    target_noise_clip: float = 0.0,
) -> None:
    """Raise a ``ValueError`` naming the first hyperparameter outside its range.

    Learning rates (or the start of their schedules) must be positive and finite, ``tau`` and
    ``gamma`` in [0, 1] (SB3's ranges: ``tau = 0`` keeps the targets fixed), sizes positive,
    ``learning_starts`` non-negative, ``policy_delay`` at least 1, the target smoothing noise
    non-negative and, when there is noise, clipped at a positive bound.
    """
    for name, value in (("learning_rate", learning_rate), ("weight_learning_rate", weight_learning_rate)):
        if value is None:
            continue
        start = value(1.0) if callable(value) else value
        if not (isinstance(start, (int, float)) and np.isfinite(start) and start > 0):
            raise ValueError(f"{name} must be a positive number (or a schedule starting positive), got {start!r}")
    if not 0.0 <= tau <= 1.0:
        raise ValueError(f"tau must lie in [0, 1], got {tau}")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
    if buffer_size < 1:
        raise ValueError(f"buffer_size must be at least 1, got {buffer_size}")
    if learning_starts < 0:
        raise ValueError(f"learning_starts must be non-negative, got {learning_starts}")
    if batch_size < 1:
        raise ValueError(f"batch_size must be at least 1, got {batch_size}")
    if policy_delay < 1:
        raise ValueError(f"policy_delay must be at least 1, got {policy_delay}")
    if target_policy_noise < 0 or target_noise_clip < 0:
        raise ValueError(
            f"target_policy_noise and target_noise_clip must be non-negative, got {target_policy_noise}, "
            f"{target_noise_clip}"
        )
    if target_policy_noise > 0 and target_noise_clip == 0:
        raise ValueError(
            f"target_policy_noise={target_policy_noise} with target_noise_clip=0 would clip the noise away: "
            "set target_noise_clip (TD3 uses 0.5)"
        )


def check_family(model: Any, *, trained_on_virtual_agents: bool) -> None:
    """Refuse to set up ``model`` from a file of another algorithm family; load any other, as SB3 does (a subclass
    loads its parent's file and the other way round).

    A family is a data source and a kind of networks. The data source of the file is its buffer class (the
    virtual agents' :class:`~sb3_ad3.common.virtual_agents.VirtualAgentBatch`, or a replay buffer), to compare
    with ``trained_on_virtual_agents`` (the loading class's). The networks are its policy class, to compare with
    the loading class's ``MlpPolicy``: a subclass of it, holding the same ``extra_networks`` (AD3's policies hold
    the weight head; TD3's hold none). SB3's ``load`` builds the model of the loading class, puts the file's data
    on it and then sets it up: here the policy class and the buffer class are the file's.
    """
    name = type(model).__name__
    saved = getattr(model, "algorithm_name", None) or "another algorithm"
    saved_from_virtual_agents = getattr(model.replay_buffer_class, "holds_virtual_agents", False)
    if saved_from_virtual_agents != trained_on_virtual_agents:
        source = (
            "an algorithm trained on IID virtual agents (UAD3, UDDPG or UTD3)"
            if saved_from_virtual_agents
            else "an algorithm with a replay buffer (AD3, TD3, DDPG, ...)"
        )
        raise ValueError(
            f"This model was saved by {source}, not by {name}'s family: load it with that algorithm's class "
            f"(the file names {saved})"
        )
    own = type(model).policy_aliases["MlpPolicy"]
    policy = model.policy_class
    extra = getattr(own, "extra_networks", ())
    if isinstance(policy, type) and issubclass(policy, own) and getattr(policy, "extra_networks", ()) == extra:
        return
    networks = getattr(policy, "__name__", repr(policy))
    if extra:  # e.g. AD3 loading a TD3 file
        raise ValueError(
            f"This model's networks ({networks}) are not {name}'s ({own.__name__}, with the {' and '.join(extra)} "
            f"head): it was saved by {saved}. To start a {name} from its actor and critics, build one and load "
            f"them into it: model = {name}('MlpPolicy', env, ...); model.set_parameters(path, exact_match=False) "
            f"(the {' and '.join(extra)} head keeps its initial values)"
        )
    raise ValueError(
        f"This model's networks ({networks}) are not {name}'s ({own.__name__}): it was saved by {saved}. Load it "
        "with the class of its family (AD3.load, UAD3.load); sb3_ad3.td3_parameters(path) gives its actor and "
        "critics for a TD3 policy's set_parameters"
    )
