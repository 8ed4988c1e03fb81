"""Checks shared by AD3, UAD3, UDDPG and UTD3: hyperparameters before anything is built, and the
class that saved a model being loaded.

Each algorithm passes what it has; the arguments it does not take keep harmless values (a
replay-buffer size of 1, no policy delay, no target noise), so one function gives every
algorithm the same ranges and the same messages.
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import stable_baselines3
from stable_baselines3.common.type_aliases import Schedule

__all__ = [
    "UnsupportedActionSpaceError",
    "check_hyperparameters",
    "check_saved_by",
    "continuous_actions_only",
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
    """``warnings.warn`` pointing at the first frame outside the library: the user's own line (an ``AD3(...)``
    call, an ``AD3.load``), however deep inside the constructors the warning is raised."""
    frame, level = sys._getframe(1), 2
    while frame.f_back is not None and str(Path(frame.f_code.co_filename).resolve()).startswith(_LIBRARY_FOLDERS):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, category, stacklevel=level)


class UnsupportedActionSpaceError(ValueError, AssertionError):
    """An algorithm of this package given an env whose actions are not continuous (a ``ValueError``; also an
    ``AssertionError``, what Stable-Baselines3 raises for the same mistake)."""


@contextlib.contextmanager
def continuous_actions_only(algorithm: str) -> Iterator[None]:
    """Turns Stable-Baselines3's generic assertion about action spaces, raised while the algorithm is built,
    into an error that says what is needed."""
    try:
        yield
    except AssertionError as error:
        if isinstance(error, UnsupportedActionSpaceError) or "as action spaces but" not in str(error):
            raise
        raise UnsupportedActionSpaceError(
            f"{algorithm} needs a continuous (Box) action space, as TD3 and DDPG do: {error}. For discrete actions "
            "use an algorithm made for them (e.g. SB3's DQN or PPO)."
        ) from error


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


def check_saved_by(model: Any, *, trained_on_virtual_agents: bool, saved_from_virtual_agents: bool) -> None:
    """Refuse to set up ``model`` from a file saved by another algorithm class (SB3 would load it).

    Our algorithms store their class name in the saved data (``algorithm_name``, set by their
    constructors); SB3's ``load`` builds the model of the loading class, puts the file's data on
    it and then sets it up, so here ``algorithm_name`` is the file's. Files saved before the name
    was stored tell only where their data came from: ``saved_from_virtual_agents`` (their buffer
    class), to compare with ``trained_on_virtual_agents`` (the loading class's).
    """
    name = type(model).__name__
    saved = getattr(model, "algorithm_name", name)
    if saved != name:
        raise ValueError(
            f"This model was saved by {saved}, not {name}: load it with {saved}.load (its networks, data "
            f"source and update are {saved}'s)"
        )
    if saved_from_virtual_agents != trained_on_virtual_agents:
        source = (
            "an algorithm trained on IID virtual agents (UAD3, UDDPG or UTD3)"
            if saved_from_virtual_agents
            else "an algorithm with a replay buffer (AD3, TD3, DDPG, ...)"
        )
        raise ValueError(f"This model was saved by {source}, not by {name}: load it with that algorithm's class")
