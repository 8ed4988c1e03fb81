"""The command line: ``sb3-ad3-zoo COMMAND [RL-Zoo options]``, our defaults put into RL-Zoo's arguments,
then RL-Zoo's own command (``rl_zoo3.train``, ``rl_zoo3.enjoy``, ...)."""

from __future__ import annotations

import argparse
import runpy
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch as th

from sb3_ad3.common.checkpoint import CheckpointError
from sb3_ad3.envs import EVAL_MAX_EPISODE_STEPS
from sb3_ad3.zoo.checkpointing import RunInterrupted
from sb3_ad3.zoo.config import (
    PAPER_EVAL_EPISODES,
    PAPER_EVAL_FREQ,
    ZooError,
    docs_page,
    plain_text,
    train_command,
    uses_paper_protocol,
    warn,
)
from sb3_ad3.zoo.registry import inference_loading, register

_COMMANDS = ("train", "enjoy", "record_video", "plot_train", "plot_from_file", "all_plots")


def _peek(argv: Sequence[str]) -> argparse.Namespace:
    """The few options our defaults depend on, spelled in full (RL-Zoo parses everything itself)."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("-conf", "--conf-file", default=None)
    parser.add_argument("-optimize", "--optimize-hyperparameters", action="store_true")
    parser.add_argument("-f", "--folder", "--log-folder", dest="folder", default=None)
    parser.add_argument("--env-kwargs", nargs="+", default=None)
    return parser.parse_known_args(list(argv))[0]


#: the front end's own flag of ``train`` (not passed to RL-Zoo)
ALLOW_NO_UPDATES = "--allow-no-updates"
#: torch threads unless ``--num-threads`` says otherwise
DEFAULT_NUM_THREADS = 1


def train_argv(argv: Sequence[str]) -> list[str]:
    """``train``'s arguments with our defaults prepended, so that the user's own options (later on the
    line) win: one torch thread, and the paper's evaluation protocol on its tasks."""
    peek = _peek(argv)
    defaults = ["--num-threads", str(DEFAULT_NUM_THREADS)]
    if uses_paper_protocol(peek.algo, peek.env, peek.conf_file) and not peek.optimize_hyperparameters:
        defaults += ["--eval-freq", str(PAPER_EVAL_FREQ), "--eval-episodes", str(PAPER_EVAL_EPISODES)]
    return [*defaults, *argv]


def enjoy_argv(argv: Sequence[str], threads: bool = True) -> list[str]:
    """``enjoy``/``record_video``: models from ``logs`` (where ``train`` writes; RL-Zoo's default,
    ``rl-trained-agents``, is its Hugging Face download folder), one torch thread (``threads``: enjoy
    has the option, record_video not), and on the paper's tasks episodes of at most Runout steps, the
    paper's evaluation length, unless ``--env-kwargs max_episode_steps:N`` says otherwise."""
    argv = list(argv)
    peek = _peek(argv)
    if peek.folder is None:
        argv = ["--folder", "logs", *argv]
    if threads:
        argv = ["--num-threads", str(DEFAULT_NUM_THREADS), *argv]
    user_sets_limit = any(item.startswith("max_episode_steps:") for item in peek.env_kwargs or [])
    if peek.env in EVAL_MAX_EPISODE_STEPS and not user_sets_limit:
        limit = f"max_episode_steps:{EVAL_MAX_EPISODE_STEPS[peek.env]}"
        if peek.env_kwargs is None:
            argv += ["--env-kwargs", limit]
        else:  # into the user's own --env-kwargs (a second one would replace it)
            position = len(argv) - 1 - argv[::-1].index("--env-kwargs")
            argv.insert(position + 1, limit)
    return argv


def describe_episodes(argv: Sequence[str]) -> str:
    """How long the episodes of ``enjoy``/``record_video`` with these (final) arguments are."""
    peek = _peek(argv)
    limits = [item.split(":", 1)[1] for item in peek.env_kwargs or [] if item.startswith("max_episode_steps:")]
    if limits and peek.env in EVAL_MAX_EPISODE_STEPS and limits[-1] == str(EVAL_MAX_EPISODE_STEPS[peek.env]):
        return (
            f"Episodes of at most {limits[-1]} steps (Table 1's Runout, the paper's evaluation length; "
            "--env-kwargs max_episode_steps:N to change)"
        )
    if limits:
        return f"Episodes of at most {limits[-1]} steps (--env-kwargs)"
    return "Episodes as long as the run's training env allows (its env_kwargs, else the env's own limit)"


def _run(prog: str, argv: list[str], target: Any, help_epilog: str | None = None) -> None:
    saved = sys.argv
    sys.argv = [prog, *argv]
    try:
        target()
    except SystemExit:
        if help_epilog is not None and ("-h" in argv or "--help" in argv):
            print(help_epilog)
        raise
    finally:
        sys.argv = saved


_TRAIN_HELP = f"""
sb3-ad3-zoo train, on top of RL-Zoo's options above:
  --num-threads N       torch threads; default here {DEFAULT_NUM_THREADS} (much faster on these small networks);
                        -1 keeps torch's default
  {ALLOW_NO_UPDATES}    run even if -n is at most learning_starts (the model would never be updated)
  --checkpoint-every N  checkpoint the run every N updates into <run folder>/checkpoints/
  --resume-checkpoint PATH  continue the run of a checkpoint (file or folder) exactly
  Ctrl-C                stops at the end of the iteration with a checkpoint, saves the model, prints the
                        command that resumes the run, and exits with status 130 (a second Ctrl-C: at once)
  defaults on the paper's tasks: --eval-freq {PAPER_EVAL_FREQ} --eval-episodes {PAPER_EVAL_EPISODES}, eval episodes
  of at most Runout steps; before training it prints the run's size and an estimated duration
  guides: {docs_page("zoo")}, {docs_page("checkpoints")}"""
_ENJOY_HELP = f"""
sb3-ad3-zoo enjoy / record_video, on top of RL-Zoo's options above: --folder logs, {DEFAULT_NUM_THREADS} torch thread
  (enjoy: --num-threads N), episodes of at most Runout steps on the paper's tasks (--env-kwargs max_episode_steps:N)"""


def main(argv: Sequence[str] | None = None) -> None:
    """``sb3-ad3-zoo COMMAND [RL-Zoo options]`` (``python -m sb3_ad3.zoo`` is the same)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(plain_text(sys.modules[__package__].__doc__ or ""))  # the package's docstring: its manual
        print(f"Commands: {', '.join(_COMMANDS)}; each takes RL-Zoo's options (COMMAND --help).")
        print("sb3-ad3-zoo --version: the version of sb3-ad3.")
        return
    if argv[0] in ("-V", "--version"):
        from sb3_ad3 import __version__

        print(f"sb3-ad3-zoo {__version__}")
        return
    command, rest = argv[0], argv[1:]
    if command not in _COMMANDS:
        raise SystemExit(f"unknown command {command!r}; use one of {', '.join(_COMMANDS)}")
    register()
    prog = f"sb3-ad3-zoo {command}"
    if command == "train":
        _train(prog, rest)
    elif command == "enjoy":
        from rl_zoo3.enjoy import enjoy

        args = enjoy_argv(rest)
        print(describe_episodes(args))
        with inference_loading():
            _run(prog, args, enjoy, _ENJOY_HELP)
    elif command == "record_video":
        args = enjoy_argv(rest, threads=False)
        print(describe_episodes(args))
        threads = th.get_num_threads()
        th.set_num_threads(DEFAULT_NUM_THREADS)
        try:
            with inference_loading():
                _run(prog, args, lambda: runpy.run_module("rl_zoo3.record_video", run_name="__main__"), _ENJOY_HELP)
        finally:
            th.set_num_threads(threads)
    else:
        _disable_broken_rliable()
        from rl_zoo3 import plots

        _run(prog, rest, getattr(plots, command))


def _train(prog: str, argv: list[str]) -> None:
    from rl_zoo3.train import train

    from sb3_ad3.zoo.manager import ZooExperimentManager  # imports RL-Zoo: only when a run starts

    rest, (every, resume) = checkpoint_options(argv)
    command = [*rest, *([CHECKPOINT_EVERY, str(every)] if every else [])]  # as typed, for the hints
    options = ZooExperimentManager.front_end_options(ALLOW_NO_UPDATES in rest, every, resume, command)
    try:
        with options:
            _run(prog, train_argv([arg for arg in rest if arg != ALLOW_NO_UPDATES]), train, _TRAIN_HELP)
    except (ZooError, CheckpointError) as error:
        raise SystemExit(f"{prog}: error: {error}") from None
    except RunInterrupted as stop:
        print(resume_hint(rest, every, stop.checkpoint), flush=True)
        raise SystemExit(130) from None  # the status of a command stopped by Ctrl-C


def resume_hint(argv: Sequence[str], every: int, checkpoint: Path | None) -> str:
    """What to say after Ctrl-C: the command that resumes the run from ``checkpoint``."""
    if checkpoint is None:
        return (
            "Interrupted. The run has no checkpoint to resume from (only off-policy algorithms write them): "
            "start it again to train it"
        )
    args = [*argv, *([CHECKPOINT_EVERY, str(every)] if every else []), RESUME_CHECKPOINT, str(checkpoint)]
    return f"Interrupted. Resume the run from its checkpoint {checkpoint} with:\n  {train_command(args)}"


CHECKPOINT_EVERY = "--checkpoint-every"
RESUME_CHECKPOINT = "--resume-checkpoint"


def checkpoint_options(argv: Sequence[str]) -> tuple[list[str], tuple[int, str | None]]:
    """Take ``--checkpoint-every N`` (updates) and ``--resume-checkpoint PATH`` out of ``train``'s arguments."""
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument(CHECKPOINT_EVERY, type=int, default=0, dest="every")
    parser.add_argument(RESUME_CHECKPOINT, default=None, dest="resume")
    options, rest = parser.parse_known_args(list(argv))
    if options.every < 0:
        raise SystemExit(f"sb3-ad3-zoo train: error: {CHECKPOINT_EVERY} must be >= 0, got {options.every}")
    return rest, (options.every, options.resume)


def _disable_broken_rliable() -> None:
    """RL-Zoo's plots use rliable when it imports; an installed but broken rliable (e.g. its ``arch``
    dependency against a newer pandas raises TypeError on import) would stop every plotting command."""
    try:
        import rliable.library  # noqa: F401
    except ImportError:
        return
    except Exception as error:  # a broken install, not a missing one
        warn(f"rliable fails to import ({type(error).__name__}: {error}); plotting without rliable's plots")
        for name in ("rliable", "rliable.library", "rliable.metrics", "rliable.plot_utils"):
            # None in sys.modules: an import of it raises ImportError (typeshed types the values as modules)
            sys.modules[name] = None  # type: ignore[assignment]
