"""``sb3-ad3-zoo COMMAND [RL-Zoo options]``: RL-Zoo's own command line (``rl_zoo3.cli``) with our algorithms
registered, after checks that read the command line (and change nothing RL-Zoo sees) and turn RL-Zoo's
tracebacks for a mistake in it into one-line errors; ``train`` prints the run's size and estimated duration."""

from __future__ import annotations

import argparse
import contextlib
import difflib
import importlib
import inspect
import shutil
import sys
from pathlib import Path
from typing import Any

import torch as th

from sb3_ad3.__main__ import versions
from sb3_ad3.common.yaml_entry import RUN_KEYS, hyperparams_path, learns_from_virtual_agents
from sb3_ad3.zoo import PAPER_ALGOS

PROG = "sb3-ad3-zoo"
#: RL-Zoo's commands (``rl_zoo3.cli``)
COMMANDS = ("train", "enjoy", "plot_train", "plot_from_file", "all_plots")
#: keys of an entry that RL-Zoo reads itself, beside the algorithm's constructor arguments
ENTRY_KEYS = frozenset((*RUN_KEYS, "callback", "noise_type", "noise_std", "policy"))


class UsageError(ValueError):
    """A mistake in the command line, reported in one line."""


def peek_parser() -> argparse.ArgumentParser:
    """The options of RL-Zoo's train and enjoy that the checks read, with RL-Zoo's defaults."""
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("-conf", "--conf-file")
    parser.add_argument("-i", "--trained-agent", default="")
    parser.add_argument("-f", "--log-folder", "--folder", dest="folder")
    parser.add_argument("-params", "--hyperparams", nargs="+", default=[])
    for name in ("--env-kwargs", "--eval-env-kwargs", "--gym-packages"):
        parser.add_argument(name, nargs="+", default=[])
    for name, default in (("--num-threads", -1), ("--eval-freq", 25000), ("--eval-episodes", 5), ("--exp-id", 0)):
        parser.add_argument(name, type=int, default=default)
    for name in ("--n-evaluations", "--trial-id", "--load-checkpoint"):
        parser.add_argument(name, type=int)
    parser.add_argument("-n", "--n-timesteps", type=int, default=-1)
    parser.add_argument("-optimize", "--optimize-hyperparameters", dest="optimize", action="store_true")
    parser.add_argument("--load-best", action="store_true")
    parser.add_argument("--load-last-checkpoint", action="store_true")
    return parser


def peek(argv: list[str]) -> argparse.Namespace:
    """The options the checks read (RL-Zoo parses the command line itself)."""
    return peek_parser().parse_known_args(argv)[0]


def nearest(word: str, choices: Any) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.5)
    return f"; did you mean {close[0]}?" if close else ""


def check_env(options: argparse.Namespace) -> None:
    import gymnasium as gym

    for module in options.gym_packages:
        importlib.import_module(module)
    if options.env not in gym.registry:
        raise UsageError(f"--env {options.env} is not a registered environment{nearest(options.env, gym.registry)}")


def parse_value(option: str, item: str) -> tuple[str, Any]:
    """``key:value`` of ``-params``/``--env-kwargs``, its value evaluated as RL-Zoo's ``StoreDict`` does."""
    import rl_zoo3.utils

    key, colon, text = item.partition(":")
    if not colon:
        guess = item.replace("=", ":", 1) if "=" in item else f"{item}:VALUE"
        raise UsageError(f"{option} {item}: an entry is key:value; did you mean {guess}?")
    try:
        return key, eval(text, vars(rl_zoo3.utils))
    except Exception as error:
        fixed = text.translate(str.maketrans("oOlI", "0011"))
        try:
            eval(fixed, {})
            guess = f"{key}:{fixed}"
        except Exception:
            guess = f'{key}:"{text}" (a string)'
        raise UsageError(
            f"{option} {item}: {text!r} is not a Python value ({type(error).__name__}); did you mean {guess}?"
        ) from None


def check_params(options: argparse.Namespace, algorithm: type) -> dict[str, Any]:
    """The ``-params`` entries as a dict; a key that neither the algorithm nor RL-Zoo takes is refused."""
    params = dict(parse_value("-params", item) for item in options.hyperparams)
    for item in options.env_kwargs + (options.eval_env_kwargs or []):
        parse_value("--env-kwargs", item)
    parameters = inspect.signature(algorithm).parameters
    if any(parameter.kind is inspect.Parameter.VAR_KEYWORD for parameter in parameters.values()):
        return params
    known = (set(parameters) | ENTRY_KEYS) - {"self", "env"}
    for key in params:
        if key not in known:
            raise UsageError(f"-params {key}: {algorithm.__name__} has no hyperparameter {key!r}{nearest(key, known)}")
    return params


def read_entry(options: argparse.Namespace, params: dict[str, Any]) -> dict[str, Any] | None:
    """The run's entry (of ``--conf-file``, with ``-params``), or None when RL-Zoo is to say what is wrong."""
    import yaml

    conf = options.conf_file
    if conf is None:
        import rl_zoo3

        conf = str(Path(rl_zoo3.__file__).parent / "hyperparams" / f"{options.algo}.yml")
        ours = Path(hyperparams_path(options.algo)) if options.algo in (*PAPER_ALGOS, "td3", "ddpg") else None
        shipped = yaml.safe_load(Path(conf).read_text()) if Path(conf).is_file() else {}
        if ours is not None and options.env not in shipped:
            where = "only a 'default' entry for it" if "default" in shipped else "no entry for it"
            where = where if Path(conf).is_file() else f"no {options.algo}.yml"
            raise UsageError(f"--algo {options.algo} needs --conf-file: RL-Zoo has {where}; Table 1's is -conf {ours}")
    if not conf.endswith((".yml", ".yaml")) or not Path(conf).is_file():
        return None
    entries = yaml.safe_load(Path(conf).read_text())
    entry = entries.get(options.env, entries.get("default"))
    return None if entry is None else {**entry, **params}


def check_optimize(options: argparse.Namespace, algorithm: type, entry: dict[str, Any] | None) -> None:
    """RL-Zoo counts ``--n-evaluations`` in callback calls: once per iteration for UAD3, UDDPG and UTD3."""
    if options.trial_id == 0:
        raise UsageError("--trial-id 0: RL-Zoo reads 0 as no trial; pass trial 0's values with -params")
    default = inspect.signature(algorithm).parameters.get("n_samples")
    n_samples = int((entry or {}).get("n_samples", getattr(default, "default", 1)))
    if options.optimize and learns_from_virtual_agents(algorithm) and (options.n_evaluations or 1) % n_samples:
        raise UsageError(f"-optimize with {options.algo}: RL-Zoo counts --n-evaluations in callback calls, one per "
                         f"iteration of n_samples={n_samples} timesteps here; pass --n-evaluations {n_samples} (one "
                         f"evaluation a trial) or k x {n_samples}")  # fmt: skip


def run_folders(options: argparse.Namespace, folder: str = "logs") -> tuple[Path, Any]:
    """The folder of the algorithm's runs and their name (RL-Zoo's ``<folder>/<algo>/<env>_<id>``)."""
    from huggingface_sb3 import EnvironmentName

    return Path(options.folder or folder) / options.algo, EnvironmentName(options.env)


def remove_empty_runs(options: argparse.Namespace, before: set[Path]) -> None:
    """After ``-optimize``: remove the run folders made since ``before`` that hold nothing but a monitor file
    without an episode (RL-Zoo makes one for the study, which never uses it), so that ``enjoy`` finds the newest
    run with a model."""
    root, name = run_folders(options)
    for folder in sorted(set(root.glob(f"{name}_*")) - before):
        files = [path for path in folder.rglob("*") if not path.is_dir()]
        if all(path.name.endswith("monitor.csv") and len(path.read_text().splitlines()) <= 2 for path in files):
            shutil.rmtree(folder, ignore_errors=True)
            print(f"Removed {folder}: the study's run folder, which holds no model")


def check_enjoy(options: argparse.Namespace) -> None:
    """A model to load where RL-Zoo's ``enjoy`` will look, else one line naming a run that has one."""
    from rl_zoo3.utils import get_latest_run_id, get_model_path

    def runs_with_a_model(folder: str) -> tuple[int, list[int]]:
        root, name = run_folders(options, folder)
        latest, found = options.exp_id or get_latest_run_id(str(root), name), []
        for exp_id in range(latest, 0, -1):
            with contextlib.suppress(AssertionError, ValueError):
                get_model_path(exp_id, str(root.parent), options.algo, name, options.load_best,
                               options.load_checkpoint, options.load_last_checkpoint)  # fmt: skip
                found.append(exp_id)
        return latest, found

    folder, (root, name) = options.folder or "rl-trained-agents", run_folders(options, "rl-trained-agents")
    latest, found = runs_with_a_model(folder)
    if options.exp_id < 0 or found[:1] == [latest]:  # -1: RL-Zoo's "no run folder"
        return
    if found:
        raise UsageError(f"{root}/{name}_{latest} holds no model to load; the newest run with one is "
                         f"{name}_{found[0]}: pass --exp-id {found[0]}")  # fmt: skip
    if options.folder is None and runs_with_a_model("logs")[1]:
        raise UsageError(f"no model in {root}/ (RL-Zoo's default folder); train wrote to logs/: pass -f logs")
    hub = "" if options.algo in PAPER_ALGOS else " (RL-Zoo's own agents: python -m rl_zoo3.load_from_hub)"
    raise UsageError(f"no run of {options.algo} on {options.env} with a model in {root}/{hub}")


def main() -> None:
    """``sb3-ad3-zoo COMMAND [RL-Zoo options]`` (``python -m sb3_ad3.zoo`` is the same), from ``sys.argv``."""
    argv = sys.argv[1:]
    if not argv or argv[0] in ("-h", "--help"):
        print(f"{sys.modules['sb3_ad3.zoo'].__doc__}\nCommands: {', '.join(COMMANDS)} (COMMAND --help: RL-Zoo's)")
        return
    if "--version" in argv or argv[0] == "-V":
        print(versions())
        return
    command, options, checked = argv[0], peek(argv[1:]), not {"-h", "--help"} & set(argv)
    if command not in COMMANDS:
        raise SystemExit(f"{PROG}: error: unknown command {command!r}{nearest(command, COMMANDS)} (one of {COMMANDS})")
    import rl_zoo3.cli
    from rl_zoo3.utils import ALGOS

    # small networks on a CPU: one torch thread is several times faster than torch's default
    th.set_num_threads(options.num_threads if options.num_threads > 0 else 1)
    root, name = run_folders(options)
    before = set(root.glob(f"{name}_*"))
    try:
        if command in ("train", "enjoy") and checked:
            check_env(options)
        if command == "train" and checked and options.algo in ALGOS:
            entry = read_entry(options, check_params(options, ALGOS[options.algo]))
            check_optimize(options, ALGOS[options.algo], entry)
            ours = options.algo in (*PAPER_ALGOS, "td3", "ddpg") and not options.trained_agent
            if entry is not None and ours and not options.optimize:
                from sb3_ad3.zoo.sizing import announce

                announce(options, ALGOS[options.algo], entry)
        elif command == "enjoy" and checked and options.algo in ALGOS:
            check_enjoy(options)
    except UsageError as error:
        raise SystemExit(f"{PROG} {command}: error: {error}") from None
    try:
        rl_zoo3.cli.main()  # RL-Zoo takes the command out of sys.argv and runs it
    finally:
        if command == "train" and options.optimize and checked:
            remove_empty_runs(options, before)
