"""Which hyperparameter file and which defaults a run gets, and how its exploration noise is described."""

from __future__ import annotations

import inspect
import re
import shlex
import sys
import sysconfig
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from sb3_ad3 import AD3, UAD3, UDDPG, UTD3, DecayingNormalActionNoise
from sb3_ad3.__main__ import DOCS_URL
from sb3_ad3.common.yaml_entry import HYPERPARAMS_DIR, NOISE_UNITS, decaying_noise, hyperparams_path
from sb3_ad3.envs import EVAL_MAX_EPISODE_STEPS

__all__ = [
    "BASELINE_ALGOS",
    "HYPERPARAMS_DIR",
    "NOISE_UNITS",
    "OUR_NOISE_KEYS",
    "PAPER_ALGOS",
    "PAPER_ENV_IDS",
    "PAPER_EVAL_EPISODES",
    "PAPER_EVAL_FREQ",
    "NoUpdatesError",
    "ZooError",
    "decaying_noise",
    "describe_noise",
    "hyperparams_path",
    "resolve_config",
    "uses_paper_protocol",
]

#: our algorithms, under the names RL-Zoo's ``--algo`` takes
PAPER_ALGOS: dict[str, type] = {"ad3": AD3, "uad3": UAD3, "uddpg": UDDPG, "utd3": UTD3}
#: SB3 algorithms the paper compares with, for which we ship Table 1 files too
BASELINE_ALGOS: tuple[str, ...] = ("td3", "ddpg")
#: the paper's tasks (Table 1 has a Runout for each)
PAPER_ENV_IDS: tuple[str, ...] = tuple(EVAL_MAX_EPISODE_STEPS)
#: the paper's evaluation protocol: every 500 updates, 100 test episodes
PAPER_EVAL_FREQ = 500
PAPER_EVAL_EPISODES = 100
# Our noise keys, beside RL-Zoo's noise_type and noise_std
OUR_NOISE_KEYS = ("noise_std_units", "noise_decay", "noise_min_std")


def docs_page(name: str) -> str:
    """The address of the guide ``docs/<name>.md`` in the project's repository."""
    return f"{DOCS_URL}/{name}.md"


def plain_text(text: str) -> str:
    """reStructuredText markup of a docstring as plain text for a terminal: ``code`` as code,
    :role:`target` as target (:role:`~a.b.c` as c, :role:`title <target>` as title)."""

    def role(match: re.Match[str]) -> str:
        target = match.group(1)
        titled = re.fullmatch(r"(.+?)\s*<[^>]+>", target)
        if titled:
            return titled.group(1)
        return target.rsplit(".", 1)[-1] if target.startswith("~") else target

    text = re.sub(r":[a-z]+(?::[a-z]+)?:`([^`]+)`", role, text)
    return re.sub(r"``(.+?)``", r"\1", text, flags=re.DOTALL)


class ZooError(ValueError):
    """A problem with a command line that ``sb3-ad3-zoo`` reports as an error message, without a traceback."""


class NoUpdatesError(ZooError):
    """A ``train`` run that would end without a single gradient update."""


def resolve_config(algo: str, env_id: str, conf_file: str | None) -> tuple[str | None, bool]:
    """Which hyperparameter file ``train`` reads: ``(path or None for RL-Zoo's default, is it ours)``.

    - an explicit ``--conf-file`` is used as given; ``paper`` means our file, ``zoo`` RL-Zoo's;
    - otherwise ours for ad3/uad3/uddpg/utd3, and for td3/ddpg when ``env_id`` is one of the paper's tasks.
    """
    if conf_file == "paper":
        return hyperparams_path(algo), True
    if conf_file == "zoo":
        return None, False
    if conf_file is not None:
        return conf_file, False
    if algo in PAPER_ALGOS or (algo in BASELINE_ALGOS and env_id in PAPER_ENV_IDS):
        return hyperparams_path(algo), True
    return None, False


def uses_paper_protocol(algo: str, env_id: str, conf_file: str | None) -> bool:
    """The paper's evaluation protocol is the default on its tasks for our algorithms, and for the
    baselines when they run with our file."""
    if env_id not in PAPER_ENV_IDS:
        return False
    return algo in PAPER_ALGOS or (algo in BASELINE_ALGOS and resolve_config(algo, env_id, conf_file)[1])


COMMAND = "sb3-ad3-zoo"


def command_name() -> str:
    """How to start the front end again, for the commands it prints: ``sb3-ad3-zoo`` as it was typed when
    that is how this process started (e.g. ``.venv/bin/sb3-ad3-zoo``), ``python -m sb3_ad3.zoo`` (the
    interpreter as typed) when that is; otherwise (the front end called from Python) this environment's
    ``sb3-ad3-zoo`` script, or this interpreter with ``-m sb3_ad3.zoo``. Never a bare name that may not be
    on ``PATH``.

    Read from how the process started (``__main__`` and ``sys.orig_argv``), not from ``sys.argv``, which
    the front end replaces with RL-Zoo's while a command runs."""
    main = sys.modules.get("__main__")
    script = getattr(main, "__file__", None)
    spec = getattr(main, "__spec__", None)
    typed = list(getattr(sys, "orig_argv", []))
    if script is not None and Path(script).name == COMMAND:  # the console script
        as_typed = next((arg for arg in typed[1:] if Path(arg).name == COMMAND), script)
        return shlex.quote(as_typed)
    if spec is not None and spec.name in ("sb3_ad3.zoo", "sb3_ad3.zoo.__main__"):  # python -m sb3_ad3.zoo
        return f"{shlex.quote(typed[0] if typed else sys.executable)} -m sb3_ad3.zoo"
    installed = Path(sysconfig.get_path("scripts")) / COMMAND
    if installed.is_file():
        return shlex.quote(str(installed))
    return f"{shlex.quote(sys.executable)} -m sb3_ad3.zoo"


def train_command(argv: Sequence[str]) -> str:
    """The ``train`` command with these arguments, as a line to paste into a shell (the hints after
    Ctrl-C and after ``-optimize``)."""
    return f"{command_name()} {shlex.join(['train', *argv])}"


def warn(message: str) -> None:
    """Warnings of the front end, on stderr (RL-Zoo reports on stdout)."""
    print(f"Warning: {message}", file=sys.stderr)


def _number(value: Any) -> str:
    """A std as the user wrote it: one number, or one per action dimension."""
    array = np.asarray(value, dtype=np.float64)
    if array.size == 1:
        return f"{float(array.reshape(-1)[0]):g}"
    return "[" + ", ".join(f"{float(v):g}" for v in array.reshape(-1)) + "]"


def _bounds(action_space: spaces.Space) -> str:
    if not isinstance(action_space, spaces.Box):
        return str(action_space)
    low, high = np.unique(action_space.low), np.unique(action_space.high)
    if low.size == 1 and high.size == 1:
        return f"actions in [{low[0]:g}, {high[0]:g}]"
    return f"actions in [{_number(action_space.low)}, {_number(action_space.high)}]"


_DEFAULT_DECAY = inspect.signature(DecayingNormalActionNoise).parameters["decay"].default


def describe_noise(
    noise_type: str, std: Any, units: str, action_space: spaces.Space, decay: Any = None, min_std: Any = None
) -> str:
    """The exploration noise in one line: its std as one number in one unit (the unit it was given in)."""
    unit = "action units" if units == "action" else "scaled units (a fraction of the half-range)"
    text = f"{noise_type}, std {_number(std)} in {unit}, {_bounds(action_space)}"
    if noise_type == "decaying-normal":
        text += f"; std x {_DEFAULT_DECAY if decay is None else decay:g} per update"
        if min_std is not None:
            text += f", floor {_number(min_std)}"
    return text
