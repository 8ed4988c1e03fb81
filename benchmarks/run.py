"""Run a benchmark grid (algorithm x task x seed) with the paper's evaluation protocol.

    python -m benchmarks.run --preset quick --jobs 2                 # from the repository root
    python -m benchmarks.run --preset paper --shard 3/50             # one slice of the grid (a job array)
    python -m benchmarks.run --preset quick --algorithms ad3,td3 --tasks Pendulum-v1 --seeds 0
    python -m benchmarks.run --preset quick --list                   # the runs, and which are done

Every ``eval_freq`` updates (500): ``eval_episodes`` (100) deterministic test episodes of at most Table 1's
Runout steps, run side by side (one batched ``predict`` per step), undiscounted; and the value estimate of
Fig. 7 with the Monte-Carlo true return from the same states (``sb3_ad3.common.callbacks``); a preset with
``truth_every`` computes the true return (the costly part, ours, not the paper's) only at the evaluations whose
update is a multiple of it, and leaves ``q_true`` and the ``bias`` columns empty at the others.

One tidy CSV per run, ``<out>/<preset>/<task>/<algorithm>__seed<k>.csv`` (one row per evaluation), with a
JSON beside it holding the run's metadata (settings, versions, git commit, machine, wall time). A run whose
CSV exists is skipped, so an interrupted grid resumes where it stopped. A run checkpoints itself every
``--checkpoint-every`` updates (default: 10,000 for presets with runs of 100,000 updates or more, such as
``paper``; none for ``quick`` and ``tiny``; 0 turns it off) into ``<algorithm>__seed<k>.checkpoints/``
(``sb3_ad3.common.checkpoint``, the two newest kept); a restarted run continues exactly from its newest
checkpoint, and its rows so far, ``*.partial.csv``, continue without duplicates or gaps. The checkpoints are
removed when the run's CSV is written. ``--shard i/n`` runs every n-th run of the grid starting at i
(1-based), so that the n tasks of a job array cover the grid disjointly:

    #SBATCH --array=1-50
    python -m benchmarks.run --preset paper --shard ${SLURM_ARRAY_TASK_ID}/50

AD3/UAD3 runs on a maze also write ``*__lambda.csv``: lambda(s) of the final agent on a grid of positions.

Overestimation is measured on three state sets at every evaluation, each against the Monte-Carlo return of
the current greedy policy from the same states:

- ``q_estimate``, ``q_true``, ``bias``, ``bias_min`` (``value_states_source``): the paper's Fig. 7 measure, on
  the algorithm's own data: states of its replay buffer (DDPG, TD3, AD3, TQC) or IID states of the batched
  model (UAD3, UDDPG, UTD3). The two families are measured on different states here.
- ``iid_q_estimate``, ``iid_q_true``, ``iid_bias``, ``iid_bias_min``, ``iid_states``: IID states of the task's
  batched model (the states UAD3 trains on), the same seeded draw for every algorithm of a task and seed
  (:func:`sb3_ad3.common.callbacks.iid_observations`, seed ``seed + 777``, at each evaluation's update).
- ``visited_q_estimate``, ..., ``visited_states``: the states the greedy policy visits in that evaluation's
  test episodes (up to ``n_states`` of them, uniformly): what the agent meets when it is used.

Results trace to their code: each JSON records the git commit. A run refuses to write into the repository's
own results folder from a tree with uncommitted changes to tracked files unless ``--allow-dirty`` is given;
results from a dirty tree (anywhere) get the diff against the commit stored beside the JSON, ``*.diff``.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import math
import os
import platform
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

if __package__ in (None, ""):  # python benchmarks/run.py
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.presets import INFO_KEYS, LAST, PRESETS, UNBIASED, Preset, run_settings
from sb3_ad3.common.callbacks import LAMBDA_FIELDS
from sb3_ad3.common.utils import load_class, write_csv_atomically

REPO = Path(__file__).resolve().parent.parent
DEFAULT_OUT = REPO / "benchmarks" / "results"
#: where a scratch preset (the smoke test) writes unless told: outside the repository, so that trying the runner
#: leaves ``git status`` clean
SCRATCH_OUT = Path(tempfile.gettempdir()) / "sb3_ad3_benchmarks"

#: columns of every results file, in order (info_* columns follow for tasks that have them)
COLUMNS = [
    "algorithm",
    "task",
    "seed",
    "update",
    "timesteps",
    "eval_return_mean",
    "eval_return_std",
    "eval_episodes",
    "eval_length_mean",
    "eval_terminated",
    "q_estimate",
    "q_true",
    "bias",
    "q1",
    "q2",
    "q_min",
    "bias_min",
    "lambda_mean",
    *LAMBDA_FIELDS,
    "value_states",
    "value_states_source",
    "iid_q_estimate",
    "iid_q_true",
    "iid_bias",
    "iid_bias_min",
    "iid_states",
    "visited_q_estimate",
    "visited_q_true",
    "visited_bias",
    "visited_bias_min",
    "visited_states",
    "train_episodes",
    "train_terminated",
    "wall_s",
    "preset",
    "sb3_ad3_version",
    "git_commit",
]


#: checkpoint interval (updates) of presets whose longest run has at least CHECKPOINT_FROM_UPDATES updates
DEFAULT_CHECKPOINT_EVERY = 10_000
CHECKPOINT_FROM_UPDATES = 100_000


def default_checkpoint_every(preset: Preset) -> int:
    """``DEFAULT_CHECKPOINT_EVERY`` for long presets (``paper``), 0 (none) for short ones."""
    return DEFAULT_CHECKPOINT_EVERY if max(preset.updates.values()) >= CHECKPOINT_FROM_UPDATES else 0


def task_slug(task: str) -> str:
    return task.replace("/", "_")


def run_path(out: Path, preset: str, algorithm: str, task: str, seed: int) -> Path:
    return Path(out) / preset / task_slug(task) / f"{algorithm}__seed{seed}.csv"


def checkpoint_dir(path: Path) -> Path:
    """The checkpoints of the run whose results file is ``path``."""
    return path.with_suffix(".checkpoints")


def shard(runs: Sequence[Any], spec: str | None) -> list[Any]:
    """``i/n`` (1-based): the runs ``i-1, i-1+n, i-1+2n, ...``; ``None``: all."""
    if not spec:
        return list(runs)
    try:
        i, n = (int(part) for part in spec.split("/"))
    except ValueError:
        raise ValueError(f"--shard takes i/n, e.g. 2/8, got {spec!r}") from None
    if not 1 <= i <= n:
        raise ValueError(f"--shard i/n needs 1 <= i <= n, got {spec!r}")
    return list(runs)[i - 1 :: n]


def git_commit(tree: Path = REPO, short: bool = False) -> str:
    """The commit of the code in ``tree`` (this repository by default), with ``-dirty`` when tracked files have
    uncommitted changes."""
    try:
        rev = ["git", "rev-parse", *(["--short"] if short else []), "HEAD"]
        out = subprocess.run(rev, cwd=tree, capture_output=True, text=True, timeout=10)
        commit = out.stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=tree,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        return (commit + ("-dirty" if dirty else "")) if commit else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def git_diff() -> str:
    """The uncommitted changes to tracked files (``git diff HEAD``)."""
    try:
        return subprocess.run(["git", "diff", "HEAD"], cwd=REPO, capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return ""


class DirtyTreeError(RuntimeError):
    """Results for the repository's own results folder from code with uncommitted changes."""


def check_clean(out: Path, commit: str, allow_dirty: bool) -> None:
    """Refuse to write into the repository's results folder from a dirty tree, unless ``allow_dirty``."""
    inside = Path(out).resolve().is_relative_to(REPO.resolve())
    if commit.endswith("-dirty") and inside and not allow_dirty:
        raise DirtyTreeError(
            f"the code has uncommitted changes to tracked files ({commit}) and the results would go to {out}, "
            "inside the repository: commit first (results must trace to their code), or pass --allow-dirty to "
            "store the diff beside each run's JSON"
        )


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as file:
            for line in file:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> dict[str, Any]:
    import gymnasium
    import stable_baselines3
    import torch

    import sb3_ad3

    versions = {
        "sb3_ad3": sb3_ad3.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "python": platform.python_version(),
    }
    try:
        import sb3_contrib

        versions["sb3_contrib"] = sb3_contrib.__version__
    except ImportError:
        pass
    return {
        "hostname": socket.gethostname(),
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "versions": versions,
    }


def build_callbacks(settings: dict[str, Any]) -> list[Any]:
    """The callbacks a run's YAML names (e.g. ``sb3_ad3.NoiseDecayCallback``)."""
    from sb3_ad3.common.yaml_entry import build_callbacks as entry_callbacks

    return entry_callbacks(settings.get("callback"))


def build_model(algorithm: str, task: str, settings: dict[str, Any], seed: int) -> tuple[Any, list[Any]]:
    """The model of one run and the callbacks its YAML names: the run's settings built as the zoo front end
    builds a YAML entry (:func:`sb3_ad3.common.yaml_entry.build_model`), on Table 1's training env."""
    from benchmarks.presets import ALGORITHMS
    from sb3_ad3.common import yaml_entry
    from sb3_ad3.envs import make_train_env

    entry = {key: value for key, value in settings.items() if key != "updates"}
    env = make_train_env(task, **(settings.get("env_kwargs") or {}))
    cls = load_class(ALGORITHMS[algorithm][1])
    return yaml_entry.build_model(cls, entry, env, seed=seed, device="cpu", verbose=0)


def _maze_lambda_grid(model: Any, task: str, path: Path, resolution: int = 50) -> None:
    """lambda(s) of the agent over a grid of maze positions (observation = (x, y) in the unit square)."""
    import numpy as np
    import torch as th

    centres = (np.arange(resolution) + 0.5) / resolution
    xs, ys = np.meshgrid(centres, centres)
    obs = np.stack([xs.ravel(), ys.ravel()], axis=1).astype(np.float32)
    with th.no_grad():
        weight = model.weight(th.as_tensor(obs)).reshape(-1).numpy()
    rows = [
        {"task": task, "x": f"{x:.4f}", "y": f"{y:.4f}", "lambda": f"{w:.6g}"}
        for (x, y), w in zip(obs, weight, strict=True)
    ]
    write_csv_atomically(path, rows, ["task", "x", "y", "lambda"])


def execute(
    preset_name: str,
    algorithm: str,
    task: str,
    seed: int,
    out: str,
    overrides: dict[str, Any] | None = None,
    checkpoint_every: int | None = None,
    allow_dirty: bool = False,
) -> dict[str, Any]:
    """One run: train with the protocol's evaluations, write its CSV (atomically, at the end) and JSON.

    Checkpoints every ``checkpoint_every`` updates (None: the preset's default, 0: none); a run with a
    checkpoint continues from its newest one. ``allow_dirty``: see :func:`check_clean`.
    """
    import numpy as np
    import torch as th
    from stable_baselines3.common.callbacks import CallbackList

    import sb3_ad3
    from sb3_ad3.common.callbacks import (
        EveryUpdates,
        OverestimationCallback,
        ParallelEvalCallback,
        iid_observations,
        measure_overestimation,
    )
    from sb3_ad3.common.checkpoint import TrainingCheckpointCallback, find_checkpoints, load_checkpoint
    from sb3_ad3.common.precision import fp32_matmul_route
    from sb3_ad3.envs import get_batched_model, make_eval_env

    th.set_num_threads(1)
    preset = _preset(preset_name, overrides)
    path = run_path(Path(out), preset.name, algorithm, task, seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".partial.csv")
    settings = run_settings(preset, algorithm, task)
    commit = git_commit()
    check_clean(Path(out), commit, allow_dirty)
    diff = git_diff() if commit.endswith("-dirty") else ""
    started = time.time()
    every = default_checkpoint_every(preset) if checkpoint_every is None else int(checkpoint_every)
    if every < 0:
        raise ValueError(f"checkpoint_every must be >= 0 (0: no checkpoints), got {every}")
    checkpoints = checkpoint_dir(path)
    checkpoint = None
    if find_checkpoints(checkpoints):
        model, checkpoint = load_checkpoint(checkpoints, device="cpu")
        if checkpoint.total_timesteps != int(settings["n_timesteps"]):
            raise ValueError(
                f"{checkpoint.path} is of a run of {checkpoint.total_timesteps} timesteps, this one has "
                f"{settings['n_timesteps']}: remove {checkpoints} to start it again"
            )
        callbacks = build_callbacks(settings)
    else:
        model, callbacks = build_model(algorithm, task, settings, seed)
    info_keys = INFO_KEYS.get(task, ())
    evaluator = ParallelEvalCallback(
        lambda: make_eval_env(task),
        eval_freq=preset.eval_freq,
        n_eval_episodes=preset.eval_episodes,
        info_keys=info_keys,
        seed=1_000_000 * (seed + 1),
        record_observations=True,
    )
    batched = get_batched_model(model.env)
    bias = OverestimationCallback(
        batched, eval_freq=preset.eval_freq, n_states=preset.n_states, seed=seed + 777, truth_every=preset.truth_every
    )

    def same_states_bias(prefix: str, observations: Any, stream: int, updates: int) -> dict[str, Any]:
        """The bias on a state set shared across algorithms (random dynamics from a generator of its own)."""
        rng = np.random.default_rng([seed + 777, updates, stream])
        value = measure_overestimation(
            model, batched, preset.n_states, rng, observations=observations, truth=bias.truth_due(updates)
        )
        return {
            f"{prefix}q_estimate": value["estimate"],
            f"{prefix}q_true": value["true_return"],
            f"{prefix}bias": value["bias"],
            f"{prefix}bias_min": value["bias_min"],
            f"{prefix}states": int(value["n_states"]),
        }

    columns = COLUMNS + [f"info_{key}" for key in info_keys]
    rows: list[dict[str, Any]] = []
    resumed: list[int] = []
    #: training episodes finished so far, and how many of them by the task's own termination (MountainCar: the
    #: flag; not a time limit); the virtual-agent algorithms have none (their columns stay empty)
    episodes = [0, 0]

    def write_partial() -> None:
        write_csv_atomically(partial, rows, columns)

    class Recorder(EveryUpdates):
        """Evaluates returns and bias at the same update and appends one row."""

        def state_dict(self) -> dict[str, Any]:
            return {
                **super().state_dict(),
                "rows": [dict(row) for row in rows],
                "resumed": list(resumed),
                "wall_s": time.time() - started,
                "updates": int(self.model._n_updates),
                "episodes": list(episodes),
            }

        def load_state_dict(self, state: dict[str, Any]) -> None:
            nonlocal started
            super().load_state_dict(state)
            rows[:] = [dict(row) for row in state["rows"]]
            resumed[:] = [*state["resumed"], state["updates"]]  # this run continues from there
            started = time.time() - state["wall_s"]  # wall_s counts the time spent training
            episodes[:] = state.get("episodes", [0, 0])

        def _on_step(self) -> bool:
            # SB3's collect_rollouts: after each env step, its dones and infos (a time limit marks truncation)
            dones = self.locals.get("dones")
            if dones is not None and algorithm not in UNBIASED:
                for done, info in zip(dones, self.locals.get("infos") or [{}] * len(dones), strict=True):
                    if done:
                        episodes[0] += 1
                        episodes[1] += not info.get("TimeLimit.truncated", False)
            return super()._on_step()

        def _evaluate(self, updates: int) -> None:
            evaluator.model, bias.model = self.model, self.model
            evaluator.num_timesteps = bias.num_timesteps = self.num_timesteps
            evaluator._evaluate(updates)
            bias._evaluate(updates)
            ret, value = evaluator.history[-1], bias.history[-1]
            row = {
                "algorithm": algorithm,
                "task": task,
                "seed": seed,
                "update": updates,
                "timesteps": self.num_timesteps,
                "eval_return_mean": ret["return_mean"],
                "eval_return_std": ret["return_std"],
                "eval_episodes": preset.eval_episodes,
                "eval_length_mean": ret["length_mean"],
                "eval_terminated": ret["terminated_fraction"],
                "q_estimate": value["estimate"],
                "q_true": value["true_return"],
                "bias": value["bias"],
                "q1": value.get("q1", ""),
                "q2": value.get("q2", ""),
                "q_min": value["q_min"],
                "bias_min": value["bias_min"],
                "lambda_mean": value.get("lambda_mean", ""),
                **{key: value.get(key, "") for key in LAMBDA_FIELDS},
                "value_states": int(value["n_states"]),
                "value_states_source": "model" if algorithm in UNBIASED else "buffer",
                **same_states_bias("iid_", iid_observations(batched, preset.n_states, seed + 777, updates), 1, updates),
                **same_states_bias("visited_", evaluator.last_observations, 2, updates),
                **({} if algorithm in UNBIASED else {"train_episodes": episodes[0], "train_terminated": episodes[1]}),
                "wall_s": round(time.time() - started, 2),
                "preset": preset.name,
                "sb3_ad3_version": sb3_ad3.__version__,
                "git_commit": commit,
            }
            for key in info_keys:
                row[f"info_{key}"] = ret[f"info_{key}"]
            rows.append(row)
            with open(partial, "a" if len(rows) > 1 else "w", newline="") as file:
                writer = csv.DictWriter(file, fieldnames=columns)
                if len(rows) == 1:
                    writer.writeheader()
                writer.writerow(row)

    recorder = Recorder(preset.eval_freq)
    track = {
        "evaluator": evaluator,
        "bias": bias,
        "recorder": recorder,
        **{f"callback{k}": callback for k, callback in enumerate(callbacks)},
    }
    keeper = []
    if every or checkpoint is not None:
        keeper.append(
            TrainingCheckpointCallback(checkpoints, every or None, keep=2, track=track, resume_from=checkpoint)
        )
    if checkpoint is not None:
        write_partial()  # its rows up to the checkpoint; the later ones come again, identical
    bias.init_callback(model)
    evaluator.init_callback(model)
    callback = CallbackList([*callbacks, recorder, *keeper])
    with fp32_matmul_route(model):  # the fastest fp32-exact kernel for every algorithm of the grid, SB3's included
        if checkpoint is None:
            model.learn(total_timesteps=int(settings["n_timesteps"]), callback=callback)
        else:
            model.learn(total_timesteps=checkpoint.remaining_timesteps, callback=callback, reset_num_timesteps=False)
    if hasattr(model, "weight") and task.startswith("AD3/Maze"):
        _maze_lambda_grid(model, task, path.with_name(path.stem + "__lambda.csv"))
    metadata = {
        "algorithm": algorithm,
        "task": task,
        "seed": seed,
        "preset": preset.name,
        "preset_description": preset.description,
        "updates": int(model._n_updates),
        "eval_freq": preset.eval_freq,
        "eval_episodes": preset.eval_episodes,
        "value_states": preset.n_states,
        "truth_every": preset.truth_every or preset.eval_freq,
        "checkpoint_every": every,
        "resumed_from_updates": resumed,
        "settings": {
            key: repr(value) if not isinstance(value, (int, float, str, list, dict, type(None))) else value
            for key, value in settings.items()
        },
        "git_commit": commit,
        "diff": path.with_suffix(".diff").name if diff else None,
        "machine": machine(),
        "started": datetime.datetime.fromtimestamp(started, datetime.UTC).isoformat(timespec="seconds"),
        "wall_s": round(time.time() - started, 1),
    }
    if diff:
        path.with_suffix(".diff").write_text(diff)
    with open(path.with_suffix(".json"), "w") as file:
        json.dump(metadata, file, indent=1, default=str)
    write_csv_atomically(path, rows, columns)
    if partial.exists():
        partial.unlink()
    shutil.rmtree(checkpoints, ignore_errors=True)
    # the studies' final return: the mean of the last LAST evaluations
    final = sum(r["eval_return_mean"] for r in rows[-LAST:]) / len(rows[-LAST:]) if rows else math.nan
    return {
        "algorithm": algorithm,
        "task": task,
        "seed": seed,
        "wall_s": metadata["wall_s"],
        "final": final,
        "path": str(path),
    }


#: relative cost of a run per update (AD3's iteration does about twice TD3's work; TQC's quantile critics more)
RUN_WEIGHT = {"tqc": 3.0, "ad3": 2.0, "ad3-proof": 2.0, "uad3": 2.0, "ad3-fixed": 1.3, "ad3-min": 1.3}


def execution_order(
    runs: Sequence[tuple[str, str, int]], tasks: Sequence[str], updates: int | dict[str, int]
) -> list[tuple[str, str, int]]:
    """The order the runs start in: task by task in the preset's order, so that the runs finished at any time
    are whole tasks but for the last (all algorithms and seeds of each), and within a task the longest first,
    so that parallel workers finish the task together."""
    position = {task: k for k, task in enumerate(tasks)}

    def cost(run: tuple[str, str, int]) -> float:
        budget = updates if isinstance(updates, int) else updates[run[1]]
        return RUN_WEIGHT.get(run[0], 1.0) * budget

    return sorted(runs, key=lambda run: (position.get(run[1], len(position)), -cost(run)))


def _preset(name: str, overrides: dict[str, Any] | None) -> Preset:
    preset = PRESETS[name]
    if overrides:
        import dataclasses

        preset = dataclasses.replace(preset, **overrides)
    return preset


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", default="quick", choices=sorted(PRESETS))
    parser.add_argument("--algorithms", help="comma-separated subset of the preset's algorithms")
    parser.add_argument("--tasks", help="comma-separated subset of the preset's tasks")
    parser.add_argument("--seeds", help="comma-separated seeds (default: the preset's)")
    parser.add_argument("--updates", type=int, help="override the updates of every task")
    parser.add_argument("--shard", help="i/n: run only every n-th run of the grid, from the i-th (1-based)")
    parser.add_argument("--jobs", type=int, default=1, help="runs in parallel processes (1 torch thread each)")
    parser.add_argument(
        "--out",
        default=None,
        help="results folder (default benchmarks/results; for the smoke-test "
        "preset tiny, a folder of the system's temporary directory)",
    )
    parser.add_argument(
        "--checkpoint-every",
        type=int,
        default=None,
        metavar="N",
        help="checkpoint every N updates (default: 10,000 for presets with runs of 100,000 updates "
        "or more, else none; 0: none); a restarted run continues from its newest checkpoint",
    )
    parser.add_argument("--list", action="store_true", help="list the runs of this slice and whether they are done")
    parser.add_argument(
        "--allow-dirty",
        action="store_true",
        help="write into the repository's results folder from a tree with uncommitted changes "
        "(each run's diff is stored beside its JSON)",
    )
    args = parser.parse_args(argv)

    preset = PRESETS[args.preset]
    overrides: dict[str, Any] = {}
    if args.updates:
        overrides["updates"] = {task: args.updates for task in preset.tasks}
    runs = preset.grid()
    if args.algorithms:
        wanted = args.algorithms.split(",")
        unknown = set(wanted) - set(preset.algorithms)
        if unknown:
            parser.error(f"algorithms not in preset {preset.name}: {sorted(unknown)}")
        runs = [run for run in runs if run[0] in wanted]
    if args.tasks:
        wanted = args.tasks.split(",")
        runs = [run for run in runs if run[1] in wanted]
    if args.seeds:
        seeds = tuple(int(s) for s in args.seeds.split(","))
        overrides["seeds"] = seeds
        keep = {(run[0], run[1]) for run in runs}
        runs = [run for run in _preset(preset.name, overrides).grid() if (run[0], run[1]) in keep]
    try:
        runs = shard(runs, args.shard)
    except ValueError as error:
        parser.error(str(error))
    out = Path(args.out) if args.out else SCRATCH_OUT if preset.scratch else DEFAULT_OUT
    # a borrowed run (another preset's results) is never run here; one that is missing there is named
    borrowed = [run for run in runs if preset.source(run) != preset.name]
    missing = [run for run in borrowed if not run_path(out, preset.source(run), *run).exists()]
    todo = [run for run in runs if run not in borrowed and not run_path(out, preset.name, *run).exists()]
    if args.list:
        for run in runs:
            state = "missing" if run in missing else "todo" if run in todo else "done"
            lender = preset.source(run)
            print(f"{state}  " + " ".join(map(str, run)) + (f"  (from {lender})" if lender != preset.name else ""))
        return 0
    if missing:
        print(
            f"preset {preset.name}: {len(missing)} borrowed runs are missing from their presets' folders: "
            + ", ".join(f"{preset.source(run)}/{' '.join(map(str, run))}" for run in missing[:5])
            + (" ..." if len(missing) > 5 else ""),
            flush=True,
        )
    if todo:
        try:
            check_clean(out, git_commit(), args.allow_dirty)
        except DirtyTreeError as error:
            parser.error(str(error))
    print(
        f"preset {preset.name}: {len(runs)} runs in this slice ({len(borrowed)} borrowed from other presets), "
        f"{len(runs) - len(todo)} done, {len(todo)} to run "
        f"(results in {out})",
        flush=True,
    )
    todo = execution_order(todo, preset.tasks, overrides.get("updates") or preset.updates)
    started = time.time()
    failures = 0

    def report(k: int, result: dict[str, Any]) -> None:
        elapsed = time.time() - started
        print(
            f"[{k}/{len(todo)}] {result['algorithm']} {result['task']} seed {result['seed']}: "
            f"final return (last {LAST} evaluations) {result['final']:.2f}, {result['wall_s']:.0f} s "
            f"(elapsed {elapsed / 60:.1f} min)",
            flush=True,
        )

    if args.jobs <= 1:
        for k, run in enumerate(todo, 1):
            report(k, execute(preset.name, *run, str(out), overrides, args.checkpoint_every, args.allow_dirty))
        return 0
    import multiprocessing

    with ProcessPoolExecutor(max_workers=args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {
            pool.submit(execute, preset.name, *run, str(out), overrides, args.checkpoint_every, args.allow_dirty): run
            for run in todo
        }
        for k, future in enumerate(as_completed(futures), 1):
            try:
                report(k, future.result())
            except Exception as error:  # keep the rest of the grid going
                failures += 1
                print(f"[{k}/{len(todo)}] FAILED {futures[future]}: {type(error).__name__}: {error}", flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
