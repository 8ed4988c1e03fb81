"""Figures and tables from the results files of :mod:`benchmarks.run` (matplotlib, Agg backend).

    python -m benchmarks.plots benchmarks/results/quick            # figures in benchmarks/results/quick/figures
    python -m benchmarks.plots results_a results_b --out figs      # merged results of several machines

Figures (those the results have data for):

- ``fig2_maze.png``, ``fig3_arm.png``, ``fig5_classic.png`` (Pendulum, Acrobot, MountainCar): mean test return
  against update periods (one period = 500 updates), each seed a thin line, the mean over seeds bold (no band,
  which could leave the return's possible range);
- ``fig4_cartpole.png``: return, average velocity and distance of the CartPole test episodes;
- ``fig7_value.png``: the value estimate (mean Q at the policy's action over the measured states), dashed the
  Monte-Carlo true return of the same states;
- ``bias.png``: bias = estimate - true return, all algorithms side by side per task;
  ``bias_sets.png``: the final bias of every run on each state set it was measured on (its own data, the shared
  IID states, the states its greedy policy visits; see :mod:`benchmarks.run`);
  ``bias_ad3_critics.png``: for AD3/UAD3, the bias of Q1, Q2, min(Q1, Q2) and the combined value;
- ``aggregate_iqm.png``, ``performance_profile.png``: rliable's IQM and performance profiles of normalised scores;
- ``lambda_maze.png``: lambda(s) of trained AD3/UAD3 agents over the maze's positions, obstacles marked;
- ``sign_rule.png``: AD3 with the "text" and the "proof" sign rule (return, bias, mean lambda).

Scores: each run's *final score* is the mean test return of its last 3 evaluations; its *AUC score* the
mean over all its evaluations (a measure of learning speed). Both are normalised per task, min-max over every
evaluation of every run of that task in the results (so 0 = the worst test return seen on the task, 1 = the
best). The IQM over runs and tasks (rliable's ``aggregate_iqm``) and the performance profiles are descriptive
(no interval). Intervals (:mod:`benchmarks.verdicts`, calibrated at these seed counts): on one task, Welch's t for a
difference and the exact permutation test for P(X > Y); across tasks, the tasks as units, the exact sign-flip test
over tasks (each env family weighing the same) and its inversion. The cross-task aggregate at fixed references is
:mod:`benchmarks.aggregate`'s.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.presets import LAST
from benchmarks.presets import PAPER_ALGORITHMS as PAPER

PERIOD = 500  # the paper's update period
ORDER = ["ddpg", "td3", "td3-delay1", "ad3", "ad3-fixed", "ad3-min", "uad3", "uddpg", "utd3", "ad3-proof", "tqc"]
COLORS = {
    "ddpg": "tab:blue",
    "td3": "tab:orange",
    "ad3": "tab:red",
    "uad3": "tab:purple",
    "uddpg": "tab:green",
    "utd3": "tab:olive",
    "td3-delay1": "tab:pink",
    "ad3-proof": "tab:brown",
    "ad3-fixed": "goldenrod",
    "ad3-min": "tab:cyan",
    "tqc": "tab:gray",
}
LABELS = {
    "ddpg": "DDPG",
    "td3": "TD3",
    "ad3": "AD3",
    "uad3": "UAD3",
    "uddpg": "UDDPG",
    "utd3": "UTD3",
    "td3-delay1": "TD3 (policy delay 1)",
    "ad3-proof": "AD3 (proof sign)",
    "ad3-fixed": "AD3-fixed",
    "ad3-min": "AD3-min",
    "tqc": "TQC (sb3-contrib)",
}
FIGURE_TASKS = {
    "fig2_maze": ["AD3/Maze1-v1", "AD3/Maze2-v1", "AD3/Maze3-v1"],
    "fig3_arm": [f"AD3/RobotArm{k}-v0" for k in range(2, 8)],
    "fig3_arm_v1": [f"AD3/RobotArm{k}-v1" for k in range(2, 8)],
    "fig5_classic": ["Pendulum-v1", "AD3/AcrobotContinuous-v0", "MountainCarContinuous-v0"],
}


_OPTIMA: dict[str, float] = {}


def maze_optimal_return(task: str) -> float | None:
    """The optimal evaluation return (Runout steps, undiscounted) of a maze task, from the planner; None elsewhere."""
    import gymnasium as gym

    if not task.startswith("AD3/Maze") or task not in gym.registry:  # e.g. the retired v0 mazes
        return None
    if task not in _OPTIMA:
        from sb3_ad3.envs import maze_optimum

        _OPTIMA[task] = maze_optimum(task).eval_return
    return _OPTIMA[task]


def _algorithms(frame: pd.DataFrame) -> list[str]:
    present = list(dict.fromkeys(frame["algorithm"]))
    return [a for a in ORDER if a in present] + [a for a in present if a not in ORDER]


def finished_runs(folder: str | Path) -> list[Path]:
    """The CSVs of the finished runs under ``folder`` (not ``*.partial.csv`` nor ``*__lambda.csv``), sorted."""
    return [
        path
        for path in sorted(Path(folder).rglob("*.csv"))
        if "__seed" in path.name and not path.name.endswith((".partial.csv", "__lambda.csv"))
    ]


def load_results(folders: Sequence[str | Path]) -> pd.DataFrame:
    """Every finished run's CSV under ``folders`` (:func:`finished_runs`), concatenated."""
    frames = [pd.read_csv(path) for folder in folders for path in finished_runs(folder)]
    if not frames:
        raise FileNotFoundError(f"no results files under {list(map(str, folders))}")
    frame = pd.concat(frames, ignore_index=True)
    return frame.drop_duplicates(subset=["algorithm", "task", "seed", "update"], keep="last")


def load_lambda_grids(folders: Sequence[str | Path]) -> pd.DataFrame | None:
    frames = []
    for folder in folders:
        for path in sorted(Path(folder).rglob("*__lambda.csv")):
            frame = pd.read_csv(path)
            algorithm, seed = path.name[: -len("__lambda.csv")].split("__seed")
            frame["algorithm"], frame["seed"] = algorithm, int(seed)
            frames.append(frame)
    return pd.concat(frames, ignore_index=True) if frames else None


def save_figure(fig, path: Path, dpi: int = 110, **kwargs) -> str:
    """Lay out, write and close a figure; return the file's name."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, **kwargs)
    plt.close(fig)
    return Path(path).name


def band(
    ax,
    frame: pd.DataFrame,
    column: str,
    algorithm: str,
    linestyle: str = "-",
    label: str | None = None,
    color: str | None = None,
) -> None:
    data = frame[frame["algorithm"] == algorithm].dropna(subset=[column])
    if data.empty:
        return
    stats = data.groupby("update")[column].agg(["mean", "std", "count"]).sort_index()
    x = stats.index.to_numpy() / PERIOD
    mean, std = stats["mean"].to_numpy(), stats["std"].fillna(0.0).to_numpy()
    color = color or COLORS.get(algorithm)
    ax.plot(
        x, mean, linestyle, color=color, label=label if label is not None else LABELS.get(algorithm, algorithm), lw=1.4
    )
    if linestyle == "-":
        ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.15, lw=0)


def seed_lines(
    ax, frame: pd.DataFrame, column: str, algorithm: str, label: str | None = None, color: str | None = None
) -> None:
    """One thin line per seed of ``algorithm`` and its mean over seeds in bold: every line is a measured curve, so
    none leaves the range the measure can take (a +/- std band can: below Acrobot's -500, say)."""
    data = frame[frame["algorithm"] == algorithm].dropna(subset=[column])
    if data.empty:
        return
    color = color or COLORS.get(algorithm)
    for _, run in data.groupby("seed"):
        run = run.sort_values("update")
        ax.plot(run["update"].to_numpy() / PERIOD, run[column].to_numpy(), color=color, lw=0.6, alpha=0.45)
    mean = data.groupby("update")[column].mean().sort_index()
    seeds = data["seed"].nunique()
    name = label if label is not None else LABELS.get(algorithm, algorithm)
    ax.plot(mean.index.to_numpy() / PERIOD, mean.to_numpy(), color=color, lw=1.6, label=f"{name} ({seeds} seeds)")


def _task_grid(
    frame: pd.DataFrame,
    tasks: list[str],
    column: str,
    ylabel: str,
    path: Path,
    title: str,
    algorithms: list[str] | None = None,
) -> bool:
    tasks = [t for t in tasks if t in set(frame["task"])]
    if not tasks:
        return False
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.6 * len(tasks), 3.6), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=False):
        data = frame[frame["task"] == task]
        for algorithm in algorithms or _algorithms(data):
            (seed_lines if column == "eval_return_mean" else band)(ax, data, column, algorithm)
        optimum = maze_optimal_return(task) if column == "eval_return_mean" else None
        if optimum is not None:
            ax.axhline(optimum, color="k", ls="--", lw=1.0, label=f"optimum ({optimum:.1f})")
        seeds = data.groupby("algorithm")["seed"].nunique().max()
        ax.set_title(f"{task} ({seeds} seeds)", fontsize=10)
        ax.set_xlabel(f"update periods ({PERIOD} updates)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(title, fontsize=11)
    save_figure(fig, path)
    return True


def learning_curves(frame: pd.DataFrame, out: Path) -> list[str]:
    written = []
    for name, tasks in FIGURE_TASKS.items():
        if _task_grid(
            frame,
            tasks,
            "eval_return_mean",
            "mean test return",
            out / f"{name}.png",
            "Test return (deterministic policy): each seed thin, the mean over seeds bold",
        ):
            written.append(f"{name}.png")
    task = "AD3/CartPoleContinuous-v0"
    data = frame[frame["task"] == task]
    if not data.empty:
        columns = [
            ("eval_return_mean", "return"),
            ("info_average_velocity", "average velocity"),
            ("info_distance", "distance"),
        ]
        fig, axes = plt.subplots(1, 3, figsize=(13.8, 3.6))
        for ax, (column, label) in zip(axes, columns, strict=False):
            if column in data:
                for algorithm in _algorithms(data):
                    seed_lines(ax, data, column, algorithm)
            ax.set_title(f"{task}: {label}", fontsize=10)
            ax.set_xlabel(f"update periods ({PERIOD} updates)")
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=8)
        save_figure(fig, out / "fig4_cartpole.png")
        written.append("fig4_cartpole.png")
    return written


def value_and_bias(frame: pd.DataFrame, out: Path) -> list[str]:
    tasks = list(dict.fromkeys(frame["task"]))
    written = []
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.6 * len(tasks), 3.6), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=False):
        data = frame[frame["task"] == task]
        for algorithm in _algorithms(data):
            band(ax, data, "q_estimate", algorithm)
            band(ax, data, "q_true", algorithm, linestyle="--", label="")
        ax.set_title(f"{task}: value estimate (solid), true return (dashed)", fontsize=9)
        ax.set_xlabel(f"update periods ({PERIOD} updates)")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    save_figure(fig, out / "fig7_value.png")
    written.append("fig7_value.png")
    if _task_grid(
        frame,
        tasks,
        "bias",
        "estimate - true return",
        out / "bias.png",
        "Overestimation: value estimate minus Monte-Carlo return of the same states (mean +/- 1 std)",
    ):
        written.append("bias.png")
    weighted = frame[frame["algorithm"].isin(["ad3", "uad3", "ad3-proof"])].copy()
    if not weighted.empty:
        weighted["bias_q1"] = weighted["q1"] - weighted["q_true"]
        weighted["bias_q2"] = weighted["q2"] - weighted["q_true"]
        pairs = [(t, a) for t in tasks for a in _algorithms(weighted[weighted["task"] == t])]
        fig, axes = plt.subplots(1, len(pairs), figsize=(4.2 * len(pairs), 3.5), squeeze=False)
        for ax, (task, algorithm) in zip(axes[0], pairs, strict=False):
            data = weighted[(weighted["task"] == task) & (weighted["algorithm"] == algorithm)]
            for column, label, color in [
                ("bias_q1", "Q1", "tab:blue"),
                ("bias_q2", "Q2", "tab:orange"),
                ("bias_min", "min(Q1,Q2)", "tab:green"),
                ("bias", "combined (lambda)", "tab:red"),
            ]:
                band(ax, data, column, algorithm, label=label, color=color)
            ax.axhline(0, color="k", lw=0.6)
            ax.set_title(f"{LABELS.get(algorithm, algorithm)} on {task}", fontsize=9)
            ax.set_xlabel("update periods")
            ax.grid(alpha=0.3)
        axes[0][0].set_ylabel("estimate - true return")
        axes[0][0].legend(fontsize=7)
        save_figure(fig, out / "bias_ad3_critics.png", dpi=100)
        written.append("bias_ad3_critics.png")
    return written


# ---------------------------------------------------------------------------------------------------------
# Scores and aggregates
# ---------------------------------------------------------------------------------------------------------


def last_measured(data: pd.DataFrame, column: str, last: int = LAST) -> float:
    """The mean of the ``last`` latest values of ``column`` that were measured (not NaN; a preset with
    ``truth_every`` measures the bias at some evaluations only); NaN if none or no such column."""
    if column not in data:
        return np.nan
    measured = data[column].to_numpy(dtype=float)
    measured = measured[~np.isnan(measured)]
    return float(measured[-last:].mean()) if len(measured) else np.nan


def run_scores(frame: pd.DataFrame, ranges: dict[str, tuple[float, float]] | None = None) -> pd.DataFrame:
    """One row per run: raw and normalised final and AUC scores, final bias, seed-level stability inputs. Scores and
    the late jitter are shares of each task's return range: ``ranges[task]`` (low, high) where given, so that
    several cuts or grids of one task share it, else the range of every evaluation of the task in ``frame``."""
    bounds = frame.groupby("task")["eval_return_mean"].agg(["min", "max"])
    for task, (low, high) in (ranges or {}).items():
        if task in bounds.index:
            bounds.loc[task] = [low, high]
    rows = []
    for (algorithm, task, seed), data in frame.groupby(["algorithm", "task", "seed"]):
        data = data.sort_values("update")
        low, high = bounds.loc[task, "min"], bounds.loc[task, "max"]
        span = high - low if high > low else 1.0
        returns = data["eval_return_mean"].to_numpy()
        final = returns[-LAST:].mean()
        rows.append(
            {
                "algorithm": algorithm,
                "task": task,
                "seed": seed,
                "updates": int(data["update"].max()),
                "final_return": final,
                "final_score": (final - low) / span,
                "auc_return": returns.mean(),
                "auc_score": ((returns - low) / span).mean(),
                # the bias at the last evaluations that measured it (every one, unless the preset has truth_every)
                "final_bias": last_measured(data, "bias"),
                # the same measure on the state sets shared by every algorithm (NaN for results without them)
                **{
                    f"final_bias_{name}": last_measured(data, column)
                    for name, column in (("iid", "iid_bias"), ("visited", "visited_bias"))
                },
                "final_bias_min": last_measured(data, "bias_min"),
                "final_estimate": data["q_estimate"].to_numpy()[-LAST:].mean(),
                "final_true": last_measured(data, "q_true"),
                # stability: mean absolute change of the test return between consecutive evaluations, 2nd half
                "late_jitter": float(np.abs(np.diff(returns[len(returns) // 2 :])).mean() / span)
                if len(returns) > 3
                else np.nan,
                # the env's own episode statistics (CartPole: distance, average velocity), last evaluations
                **{f"final_{c}": data[c].to_numpy()[-LAST:].mean() for c in data.columns if c.startswith("info_")},
            }
        )
    return pd.DataFrame(rows)


def score_matrix(scores: pd.DataFrame, algorithm: str, tasks: list[str], column: str) -> np.ndarray | None:
    """(runs, tasks) array of one algorithm's scores, seeds present on every task only."""
    data = scores[(scores["algorithm"] == algorithm) & scores["task"].isin(tasks)]
    if set(data["task"]) != set(tasks):
        return None
    table = data.pivot(index="seed", columns="task", values=column)[tasks].dropna()
    return table.to_numpy() if len(table) else None


def interval_estimates(matrices: dict[str, np.ndarray], stat: str = "iqm") -> dict[str, tuple[float, float, float]]:
    """``stat`` (``"iqm"``: rliable's IQM; ``"mean"``) of each algorithm's (runs, tasks) matrix, descriptive:
    ``(point, nan, nan)`` per algorithm (a level over runs and tasks has no calibrated interval at these counts; the
    comparisons do, :func:`pair_intervals`)."""
    from benchmarks.verdicts import Interval

    def point(m: np.ndarray) -> float:
        if stat == "mean":
            return float(m.mean())
        flat = np.sort(m.ravel())
        cut = int(0.25 * flat.size)
        return float(flat[cut : flat.size - cut].mean())

    return {a: Interval(point(m), np.nan, np.nan, "descriptive") for a, m in matrices.items()}


def performance_profile(matrices: dict[str, np.ndarray], taus: np.ndarray) -> tuple[dict[str, np.ndarray], None]:
    """Fraction of runs with normalised score > tau, descriptive (the bootstrap bands it had do not keep their level
    at these seed counts)."""
    return {a: (m.ravel()[None, :] > taus[:, None]).mean(axis=1) for a, m in matrices.items()}, None


def aggregates(scores: pd.DataFrame, out: Path) -> tuple[list[str], list[str]]:
    """IQM tables (markdown lines) and figures of the paper's algorithms over all tasks, and of every algorithm
    over the tasks they all ran."""
    from rliable import plot_utils

    lines: list[str] = []
    written: list[str] = []
    all_tasks = list(dict.fromkeys(scores["task"]))
    groups = []
    paper = [a for a in PAPER if a in set(scores["algorithm"])]
    if paper:
        groups.append(("paper algorithms, all tasks", paper, all_tasks))
    if "tqc" in set(scores["algorithm"]) and paper:
        # the outside reference, on the tasks it ran (and every paper algorithm ran)
        with_tqc = [*paper, "tqc"]
        common = [
            t for t in all_tasks if all(((scores["algorithm"] == a) & (scores["task"] == t)).any() for a in with_tqc)
        ]
        if common:
            groups.append(("with TQC as outside reference, the tasks TQC ran", with_tqc, common))
    for title, algorithms, tasks in groups:
        lines.append(
            f"**{title}** ({', '.join(tasks)}); IQM of normalised scores (descriptive, no interval), mean final bias"
        )
        lines.append("")
        lines.append("| algorithm | runs | IQM final score | IQM AUC score | mean final score | final bias |")
        lines.append("|---|---|---|---|---|---|")
        finals, aucs = {}, {}
        for algorithm in algorithms:
            final = score_matrix(scores, algorithm, tasks, "final_score")
            auc = score_matrix(scores, algorithm, tasks, "auc_score")
            if final is not None and auc is not None:
                finals[algorithm], aucs[algorithm] = final, auc
        iqm_final = interval_estimates(finals)
        iqm_auc = interval_estimates(aucs)
        mean_final = interval_estimates(finals, stat="mean")
        for algorithm in finals:
            bias = scores[(scores["algorithm"] == algorithm) & scores["task"].isin(tasks)]["final_bias"].mean()
            f, a, m = iqm_final[algorithm], iqm_auc[algorithm], mean_final[algorithm]
            lines.append(
                f"| {LABELS.get(algorithm, algorithm)} | {finals[algorithm].size} | "
                f"{interval_cell(f, '.3f')} | {interval_cell(a, '.3f')} | "
                f"{interval_cell(m, '.3f')} | {bias:.2f} |"
            )
        lines.append("")
        if title.startswith("paper") and finals:
            fig, axes = plt.subplots(1, 2, figsize=(10, 0.6 * len(finals) + 1.6))
            for ax, (name, estimates) in zip(axes, [("final score", iqm_final), ("AUC score", iqm_auc)], strict=False):
                names = list(estimates)
                y = np.arange(len(names))
                points = np.array([estimates[n][0] for n in names])
                errors = np.nan_to_num(  # descriptive points: no bars
                    np.array([[estimates[n][0] - estimates[n][1], estimates[n][2] - estimates[n][0]] for n in names]).T
                )
                ax.errorbar(
                    points,
                    y,
                    xerr=errors,
                    fmt="o",
                    color="k",
                    ecolor=[COLORS.get(n, "k") for n in names],
                    elinewidth=6,
                    alpha=0.8,
                )
                ax.set_yticks(y, [LABELS.get(n, n) for n in names])
                ax.set_xlabel(f"IQM of normalised {name} (descriptive)")
                ax.grid(alpha=0.3, axis="x")
            save_figure(fig, out / "aggregate_iqm.png")
            written.append("aggregate_iqm.png")
            taus = np.linspace(0.0, 1.0, 41)
            profiles, intervals = performance_profile(finals, taus)
            fig, ax = plt.subplots(figsize=(6.4, 4.2))
            plot_utils.plot_performance_profiles(
                profiles,
                taus,
                performance_profile_cis=intervals,
                ax=ax,
                colors={a: COLORS.get(a, "k") for a in profiles},
                xlabel="normalised final score $\\tau$",
                ylabel="fraction of runs with score > $\\tau$",
            )
            from matplotlib.lines import Line2D

            ax.legend(
                [Line2D([0], [0], color=COLORS.get(a, "k"), lw=2) for a in profiles],
                [LABELS.get(a, a) for a in profiles],
                fontsize=8,
                loc="lower left",
            )
            save_figure(fig, out / "performance_profile.png")
            written.append("performance_profile.png")
    return lines, written


#: the paper's pairwise claims: (X, Y) reads "X beats Y"
PAIRS = (("ad3", "td3"), ("uad3", "uddpg"), ("uad3", "ad3"), ("uad3", "td3"))


def pair_intervals(
    x: np.ndarray,
    y: np.ndarray,
    stats: Sequence[str] = ("p_improve", "difference"),
    tasks: Sequence[str] | None = None,
) -> dict[str, tuple[float, float, float]]:
    """For (runs, tasks) score matrices of X and Y: P(X > Y) (``"p_improve"``: the share of pairs of runs X wins,
    ties one half, averaged over tasks) and the difference of mean scores mean(X) - mean(Y) (``"difference"``),
    those of ``stats``, each ``(point, low, high)``. On one task: Welch's t interval, and P(X > Y)'s exact
    permutation p-value (its ends NaN). Across tasks, the tasks as units: the sign-flip interval, each env family of
    ``tasks`` weighing the same (equal weights without ``tasks``). See :mod:`benchmarks.verdicts`."""
    from benchmarks import verdicts

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape[1] == 1:
        one = {"p_improve": verdicts.p_improve, "difference": verdicts.welch}
        return {name: one[name](x[:, 0], y[:, 0]) for name in stats}
    weights = verdicts.family_weights(tasks) if tasks is not None else np.ones(x.shape[1])
    across = {
        "p_improve": lambda: verdicts.aggregate_p_improve(x, y, weights),
        "difference": lambda: verdicts.aggregate_difference(x, y, weights),
    }
    return {name: across[name]() for name in stats}


def interval_cell(stat: tuple[float, float, float], fmt: str) -> str:
    """``point [low, high]`` in ``fmt``; ``point (p = ...)`` for a part decided by a permutation test;
    ``point [undefined: no spread]`` where every run has the same value; ``point`` alone where descriptive."""
    p = getattr(stat, "p_value", np.nan)
    if not np.isnan(p):
        return f"{stat[0]:{fmt}} (permutation p = {p:.2f})"
    if getattr(stat, "method", "") == "descriptive":
        return f"{stat[0]:{fmt}}"
    if np.isnan(stat[1]) or np.isnan(stat[2]):
        return f"{stat[0]:{fmt}} [undefined: no spread]"
    return f"{stat[0]:{fmt}} [{stat[1]:{fmt}}, {stat[2]:{fmt}}]"


def pairwise_table(scores: pd.DataFrame, pairs: Sequence[tuple[str, str]] = PAIRS) -> list[str]:
    """Markdown table: for each pair (X, Y) of :data:`PAIRS` both ran, per task and over all their common tasks,
    P(X > Y) on the final and on the AUC scores, the difference of the final scores (normalised; raw final return
    per task) and, per task, the difference of the final |bias|, each with its interval."""
    present = set(scores["algorithm"])
    lines = [
        "| X vs Y | tasks | seeds X / Y | P(X > Y), final [95% CI] | P(X > Y), AUC [95% CI] | "
        "mean final score X - Y [95% CI] | final return X - Y (raw) [95% CI] | final abs(bias) X - Y [95% CI] |",
        "|---|---|---|---|---|---|---|---|",
    ]

    cell = interval_cell

    for x_name, y_name in pairs:
        if x_name not in present or y_name not in present:
            continue
        tasks = [
            t
            for t in dict.fromkeys(scores["task"])
            if {x_name, y_name} <= set(scores[scores["task"] == t]["algorithm"])
        ]
        for label, chosen in [*[(t, [t]) for t in tasks], ("all tasks above", tasks)]:
            x = score_matrix(scores, x_name, chosen, "final_score")
            y = score_matrix(scores, y_name, chosen, "final_score")
            if x is None or y is None or len(x) < 2 or len(y) < 2:
                continue
            stats = pair_intervals(x, y, tasks=chosen)
            auc = pair_intervals(
                score_matrix(scores, x_name, chosen, "auc_score"),
                score_matrix(scores, y_name, chosen, "auc_score"),
                stats=["p_improve"],
                tasks=chosen,
            )["p_improve"]
            raw = bias = "-"
            if len(chosen) == 1:
                matrices = {
                    c: (score_matrix(scores, x_name, chosen, c), score_matrix(scores, y_name, chosen, c))
                    for c in ("final_return", "final_bias")
                }
                raw = cell(pair_intervals(*matrices["final_return"], stats=["difference"])["difference"], "+.2f")
                bias = cell(
                    pair_intervals(*(np.abs(m) for m in matrices["final_bias"]), stats=["difference"])["difference"],
                    "+.2f",
                )
            lines.append(
                f"| {LABELS.get(x_name, x_name)} vs {LABELS.get(y_name, y_name)} | {label} | "
                f"{len(x)} / {len(y)} | {cell(stats['p_improve'], '.2f')} | {cell(auc, '.2f')} | "
                f"{cell(stats['difference'], '+.3f')} | {raw} | {bias} |"
            )
    return lines


#: the state sets of a run's bias: (score column, label)
BIAS_SETS = (
    ("final_bias", "own data (Fig. 7)"),
    ("final_bias_iid", "IID model states"),
    ("final_bias_visited", "greedy-visited states"),
)
#: the family comparisons of the bias (unbiased framework against its replay-buffer counterpart), then AD3 vs TD3
BIAS_PAIRS = (("uad3", "ad3"), ("uddpg", "ddpg"), ("ad3", "td3"))


def bias_sets_table(scores: pd.DataFrame, pairs: Sequence[tuple[str, str]] = BIAS_PAIRS) -> list[str]:
    """Markdown table: for each pair (X, Y) and each state set both were measured on, per task, the final bias
    of each (mean +/- std over seeds), the difference of the mean bias and of the mean |bias| with 95% Welch
    intervals, and P(|bias X| < |bias Y|) (rliable's probability of improvement on -|bias|, scale-free, so
    also over all tasks). The own-data set compares replay states with IID states across families: read the
    shared sets for those pairs."""
    present = set(scores["algorithm"])
    lines = [
        "| X vs Y | state set | task | bias X | bias Y | bias X - Y [95% CI] | abs(bias) X - Y [95% CI] | "
        "P(abs(bias) X < Y) [95% CI] |",
        "|---|---|---|---|---|---|---|---|",
    ]

    cell = interval_cell

    def spread(values: np.ndarray) -> str:
        return f"{values.mean():+.2f} +/- {values.std(ddof=1) if values.size > 1 else 0.0:.2f}"

    for x_name, y_name in pairs:
        if x_name not in present or y_name not in present:
            continue
        for column, label in BIAS_SETS:
            if column not in scores or scores[column].isna().all():
                continue
            measured = scores.dropna(subset=[column])
            tasks = [
                t
                for t in dict.fromkeys(measured["task"])
                if {x_name, y_name} <= set(measured[measured["task"] == t]["algorithm"])
            ]
            overall = [("all tasks above", tasks)] if len(tasks) > 1 else []
            for name, chosen in [*[(t, [t]) for t in tasks], *overall]:
                x = score_matrix(measured, x_name, chosen, column)
                y = score_matrix(measured, y_name, chosen, column)
                if x is None or y is None or len(x) < 2 or len(y) < 2:
                    continue
                p_lower = pair_intervals(-np.abs(x), -np.abs(y), stats=["p_improve"], tasks=chosen)["p_improve"]
                if len(chosen) == 1:
                    bias = cell(pair_intervals(x, y, stats=["difference"])["difference"], "+.2f")
                    absolute = cell(pair_intervals(np.abs(x), np.abs(y), stats=["difference"])["difference"], "+.2f")
                    own = (spread(x), spread(y))
                else:
                    bias = absolute = "-"
                    own = ("-", "-")
                lines.append(
                    f"| {LABELS.get(x_name, x_name)} vs {LABELS.get(y_name, y_name)} | {label} | {name} | "
                    f"{own[0]} | {own[1]} | {bias} | {absolute} | {cell(p_lower, '.2f')} |"
                )
    return lines


def bias_sets(scores: pd.DataFrame, out: Path) -> str | None:
    """Final bias per run on each state set, per task: a point per seed, a bar at the mean."""
    sets = [(c, label) for c, label in BIAS_SETS if c in scores and scores[c].notna().any()]
    if len(sets) < 2:
        return None
    tasks = list(dict.fromkeys(scores["task"]))
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.8 * len(tasks), 3.8), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=False):
        data = scores[scores["task"] == task]
        algorithms = _algorithms(data)
        width = 0.8 / max(len(algorithms), 1)
        for k, algorithm in enumerate(algorithms):
            d = data[data["algorithm"] == algorithm]
            for j, (column, _) in enumerate(sets):
                values = d[column].dropna().to_numpy()
                if not values.size:
                    continue
                x = j - 0.4 + (k + 0.5) * width
                ax.bar(
                    x,
                    values.mean(),
                    width=width * 0.9,
                    color=COLORS.get(algorithm),
                    alpha=0.35,
                    label=LABELS.get(algorithm, algorithm) if j == 0 else None,
                )
                ax.plot(np.full(values.size, x), values, "o", color=COLORS.get(algorithm), ms=3)
        ax.axhline(0, color="k", lw=0.6)
        ax.set_xticks(range(len(sets)), [label for _, label in sets], fontsize=8)
        ax.set_title(f"{task}: final bias per state set", fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("estimate - Monte-Carlo return")
    axes[0][0].legend(fontsize=7)
    save_figure(fig, out / "bias_sets.png")
    return "bias_sets.png"


def per_task_table(scores: pd.DataFrame) -> list[str]:
    shared = [(c, label) for c, label in BIAS_SETS[1:] if c in scores and scores[c].notna().any()]
    lines = [
        "| task | algorithm | seeds | final return (mean +/- std over seeds) | fraction of the optimum "
        "(mazes) | seeds with final return > 0 | AUC return | final estimate | final true return | final bias "
        "(own data) | " + "".join(f"final bias ({label}) | " for _, label in shared) + "late jitter |",
        "|---|---|---|---|---|---|---|---|---|---|" + "---|" * len(shared) + "---|",
    ]
    for task in dict.fromkeys(scores["task"]):
        data = scores[scores["task"] == task]
        optimum = maze_optimal_return(task)
        for algorithm in _algorithms(data):
            d = data[data["algorithm"] == algorithm]
            fraction = f"{d['final_return'].mean() / optimum:.2f}" if optimum else "-"
            lines.append(
                f"| {task} | {LABELS.get(algorithm, algorithm)} | {len(d)} | {d['final_return'].mean():.2f} +/- "
                f"{d['final_return'].std(ddof=1) if len(d) > 1 else 0.0:.2f} | {fraction} | "
                f"{int((d['final_return'] > 0).sum())}/{len(d)} | {d['auc_return'].mean():.2f} | "
                f"{d['final_estimate'].mean():.2f} | {d['final_true'].mean():.2f} | {d['final_bias'].mean():.2f} | "
                + "".join(f"{d[c].mean():.2f} | " for c, _ in shared)
                + f"{d['late_jitter'].mean():.3f} |"
            )
    info = [c for c in scores.columns if c.startswith("final_info_")]
    for task in dict.fromkeys(scores["task"]):
        data = scores[scores["task"] == task].dropna(subset=info, how="all") if info else scores.iloc[:0]
        if data.empty:
            continue
        names = [c[len("final_info_") :].replace("_", " ") for c in info]
        lines += [
            "",
            f"{task}, the env's episode statistics (last {LAST} evaluations, mean +/- std over seeds):",
            "",
            "| algorithm | " + " | ".join(names) + " |",
            "|---|" + "---|" * len(info),
        ]
        for algorithm in _algorithms(data):
            d = data[data["algorithm"] == algorithm]
            cells = [f"{d[c].mean():.3f} +/- {d[c].std(ddof=1) if len(d) > 1 else 0.0:.3f}" for c in info]
            lines.append(f"| {LABELS.get(algorithm, algorithm)} | " + " | ".join(cells) + " |")
    return lines


def lambda_maze(grids: pd.DataFrame, out: Path) -> str | None:
    from sb3_ad3.envs.maze import CELL, START_CELL, barrier_boxes, goal_cell

    keys = list(grids.groupby(["task", "algorithm", "seed"]).groups)
    if not keys:
        return None
    # one row per maze, its agents (algorithm, seed) side by side, at most 6 a row
    tasks = list(dict.fromkeys(k[0] for k in sorted(keys)))
    rows = [[k for k in sorted(keys) if k[0] == task][:6] for task in tasks]
    width = max(len(row) for row in rows)
    fig, axes = plt.subplots(len(rows), width, figsize=(3.9 * width, 3.6 * len(rows)), squeeze=False)
    for ax in axes.flat:
        ax.set_visible(False)
    panels = [(axes[r][c], key) for r, row in enumerate(rows) for c, key in enumerate(row)]
    for ax, (task, algorithm, seed) in panels:
        ax.set_visible(True)
        data = grids[(grids["task"] == task) & (grids["algorithm"] == algorithm) & (grids["seed"] == seed)]
        xs, ys = np.sort(data["x"].unique()), np.sort(data["y"].unique())
        table = data.pivot_table(index="y", columns="x", values="lambda").loc[ys, xs].to_numpy()
        image = ax.imshow(table, origin="lower", extent=(0, 1, 0, 1), vmin=0, vmax=1, cmap="coolwarm")
        lines = int(task.split("Maze")[1][0])
        for x0, y0, x1, y1 in barrier_boxes(lines):
            ax.add_patch(
                plt.Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="none", edgecolor="k", hatch="///", lw=1.0)
            )
        for (column, row), text in ((goal_cell(lines), "G"), (START_CELL, "S")):
            ax.add_patch(
                plt.Rectangle((column * CELL, row * CELL), CELL, CELL, facecolor="none", edgecolor="gold", lw=1.5)
            )
            ax.text((column + 0.5) * CELL, (row + 0.5) * CELL, text, ha="center", va="center", fontsize=8)
        ax.set_title(f"{LABELS.get(algorithm, algorithm)} seed {seed}, {task}", fontsize=8)
        ax.set_xlabel("x")
    for row in axes:
        row[0].set_ylabel("y")
    fig.colorbar(image, ax=axes.ravel().tolist(), label="lambda(s): weight of Q2", shrink=0.9)
    fig.savefig(out / "lambda_maze.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return "lambda_maze.png"


def sign_rule(frame: pd.DataFrame, out: Path) -> str | None:
    tasks = [t for t in dict.fromkeys(frame[frame["algorithm"] == "ad3-proof"]["task"])]
    if not tasks or not (frame["algorithm"] == "ad3").any():
        return None
    task = tasks[0]
    data = frame[(frame["task"] == task) & frame["algorithm"].isin(["ad3", "ad3-proof"])].copy()
    data["critic_gap"] = (data["q1"] - data["q2"]).abs()
    fig, axes = plt.subplots(1, 4, figsize=(17, 3.5))
    panels = [
        ("eval_return_mean", "test return"),
        ("bias", "bias (combined)"),
        ("lambda_mean", "mean lambda(s)"),
        ("critic_gap", "|mean Q1 - mean Q2|"),
    ]
    for ax, (column, label) in zip(axes, panels, strict=False):
        for algorithm in ("ad3", "ad3-proof"):
            band(ax, data, column, algorithm, label="AD3, text rule" if algorithm == "ad3" else "AD3, proof rule")
        ax.set_title(f"{task}: {label}", fontsize=9)
        ax.set_xlabel("update periods")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    save_figure(fig, out / "sign_rule.png")
    return "sign_rule.png"


# ---------------------------------------------------------------------------------------------------------
# Width study: the same runs at several network widths
# ---------------------------------------------------------------------------------------------------------


def width_scores(
    folders: dict[str, Sequence[str | Path]], tasks: Sequence[str], algorithms: Sequence[str], updates: int
) -> pd.DataFrame:
    """One row per run and width: final return (mean of the last evaluations up to ``updates``), for each
    ``label -> results folders`` of ``folders`` (e.g. ``{"[64, 64]": [...medium], "[400, 300]": [...wide]}``).

    Runs longer than ``updates`` are cut at ``updates`` (their evaluations after it are dropped), which is a
    run of ``updates`` updates when nothing of the run depends on its total length (true of these presets:
    constant learning rates, noise decayed per update)."""
    rows = []
    for label, paths in folders.items():
        frame = load_results(paths)
        frame = frame[frame["task"].isin(tasks) & frame["algorithm"].isin(algorithms) & (frame["update"] <= updates)]
        for (algorithm, task, seed), data in frame.groupby(["algorithm", "task", "seed"]):
            data = data.sort_values("update")
            if int(data["update"].max()) != updates:
                continue  # an unfinished or shorter run
            rows.append(
                {
                    "width": label,
                    "algorithm": algorithm,
                    "task": task,
                    "seed": int(seed),
                    "final_return": float(data["eval_return_mean"].to_numpy()[-LAST:].mean()),
                }
            )
    return pd.DataFrame(rows, columns=["width", "algorithm", "task", "seed", "final_return"])


def width_figure(
    scores: pd.DataFrame,
    widths: Sequence[str],
    out: Path,
    name: str = "width_study.png",
    by: str = "width",
    xlabel: str = "actor and critic hidden layers",
    title: str = "Final return against network width",
) -> str | None:
    """Final return against network width (or another setting, the column ``by`` of ``scores``), per task
    (panels) and algorithm (lines through the means, a dot per seed), the maze optimum drawn."""
    if scores.empty:
        return None
    tasks = list(dict.fromkeys(scores["task"]))
    fig, axes = plt.subplots(1, len(tasks), figsize=(5.2 * len(tasks), 3.9), squeeze=False)
    algorithms = [a for a in ORDER if a in set(scores["algorithm"])]
    for ax, task in zip(axes[0], tasks, strict=False):
        data = scores[scores["task"] == task]
        for k, algorithm in enumerate(algorithms):
            d = data[data["algorithm"] == algorithm]
            offset = (k - (len(algorithms) - 1) / 2) * 0.06
            xs, means = [], []
            for j, width in enumerate(widths):
                values = d[d[by] == width]["final_return"].to_numpy()
                if values.size:
                    ax.plot(
                        np.full(values.size, j + offset), values, "o", color=COLORS.get(algorithm), ms=3.5, alpha=0.7
                    )
                    xs.append(j + offset)
                    means.append(values.mean())
            ax.plot(xs, means, "-", color=COLORS.get(algorithm), lw=1.6, label=LABELS.get(algorithm, algorithm))
        optimum = maze_optimal_return(task)
        if optimum is not None:
            ax.axhline(optimum, color="k", ls="--", lw=1.0, label=f"optimum ({optimum:.1f})")
        ax.set_xticks(range(len(widths)), list(widths))
        ax.set_xlabel(xlabel)
        ax.set_ylabel("final test return")
        ax.set_title(task, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"{title} (a dot per seed, lines through the means)", fontsize=10)
    save_figure(fig, out / name)
    return name


def width_table(
    scores: pd.DataFrame,
    widths: Sequence[str],
    pairs: Sequence[tuple[str, str]] = (("uad3", "ad3"), ("ad3", "td3"), ("uad3", "uddpg")),
    by: str = "width",
) -> list[str]:
    """Markdown: per task and width (or the column ``by``), each algorithm's final return (mean +/- std, seeds
    above 0), and the raw final-return difference of each pair with its 95% Welch interval."""
    algorithms = [a for a in ORDER if a in set(scores["algorithm"])]
    lines = [
        f"| task | {by} | "
        + " | ".join(LABELS.get(a, a) for a in algorithms)
        + " | "
        + " | ".join(f"{LABELS[x]} - {LABELS[y]} [95% CI]" for x, y in pairs)
        + " |",
        "|---|---|" + "---|" * (len(algorithms) + len(pairs)),
    ]
    for task in dict.fromkeys(scores["task"]):
        for width in widths:
            data = scores[(scores["task"] == task) & (scores[by] == width)]
            if data.empty:
                continue
            cells = []
            for algorithm in algorithms:
                values = data[data["algorithm"] == algorithm]["final_return"].to_numpy()
                cells.append(
                    f"{values.mean():.1f} +/- {values.std(ddof=1) if values.size > 1 else 0.0:.1f} "
                    f"({int((values > 0).sum())}/{values.size} > 0)"
                    if values.size
                    else "-"
                )
            for x, y in pairs:
                a = data[data["algorithm"] == x]["final_return"].to_numpy()
                b = data[data["algorithm"] == y]["final_return"].to_numpy()
                if a.size >= 2 and b.size >= 2:
                    d = pair_intervals(a[:, None], b[:, None], stats=["difference"])["difference"]
                    cells.append(interval_cell(d, "+.1f"))
                else:
                    cells.append("-")
            lines.append(f"| {task} | {width} | " + " | ".join(cells) + " |")
    return lines


def _bias_section(scores: pd.DataFrame) -> list[str]:
    table = bias_sets_table(scores)
    if len(table) <= 2:
        return []
    return [
        "## Overestimation on the same states",
        "",
        "Final bias (mean of the last evaluations' estimate - Monte-Carlo return) per state set: the own-data "
        "set is the replay buffer for DDPG, TD3 and AD3 and IID model states for UAD3 and UDDPG; the IID set is "
        "the same seeded draw of model states for every algorithm; the visited set is the states the greedy "
        "policy meets in its test episodes. 95% intervals: Welch's t per task; P(abs(bias) X < Y): the exact "
        "permutation test per task, the sign-flip test over tasks (each env family weighing the same) across them.",
        "",
        *table,
        "",
    ]


def seeds_a_side(scores: pd.DataFrame, pairs: Sequence[tuple[str, str]] = PAIRS) -> str:
    """How many seeds each side of the pairwise claims has, per task: ``3 seeds``, or ``2-3 seeds`` when the
    number varies (the algorithms of the pairs that ran; every algorithm when none did)."""
    present = set(scores["algorithm"])
    compared = {name for pair in pairs if set(pair) <= present for name in pair} or present
    counts = scores[scores["algorithm"].isin(compared)].groupby(["algorithm", "task"])["seed"].nunique()
    low, high = int(counts.min()), int(counts.max())
    return f"{low} seed{'s' if high > 1 else ''}" if low == high else f"{low}-{high} seeds"


def verdicts_note(scores: pd.DataFrame) -> list[str]:
    """The procedures' simulated false-separation rates and power at the seed counts of ``scores``
    (:func:`benchmarks.verdicts.calibration_note`)."""
    from benchmarks.verdicts import calibration_note

    return calibration_note(seeds_a_side(scores))


def make_all(folders: Sequence[str | Path], out: str | Path | None = None) -> dict[str, object]:
    """Every figure and ``summary.md`` (tables) into ``out`` (default ``<first folder>/figures``)."""
    frame = load_results(folders)
    out = Path(out) if out is not None else Path(folders[0]) / "figures"
    out.mkdir(parents=True, exist_ok=True)
    written = learning_curves(frame, out) + value_and_bias(frame, out)
    scores = run_scores(frame)
    scores.to_csv(out / "run_scores.csv", index=False)
    lines, figures = aggregates(scores, out)
    written += figures
    name = bias_sets(scores, out)
    if name:
        written.append(name)
    grids = load_lambda_grids(folders)
    if grids is not None:
        name = lambda_maze(grids, out)
        if name:
            written.append(name)
    name = sign_rule(frame, out)
    if name:
        written.append(name)
    summary = [
        "# Summary of the results",
        "",
        f"{frame.groupby(['algorithm', 'task', 'seed']).ngroups} runs; final = mean of the last {LAST} "
        "evaluations; scores normalised per task (min-max over every evaluation of that task).",
        "",
        *lines,
        "## The paper's pairwise claims",
        "",
        "P(X > Y): rliable's probability of improvement, the chance that a run of X scores above a run of Y "
        "on the same task (0.5 = no difference), averaged over tasks, on the final score and on the AUC score "
        "(learning speed); abs(bias): the final |estimate - Monte-Carlo return|. Per task: Welch's t 95% "
        "intervals, and for P(X > Y) the exact permutation p-value (separated when p <= 0.05). Over the tasks "
        "above, the tasks as units: the sign-flip test over every sign pattern, each env family weighing the same, "
        "and its 95% inversion (unbounded below 6 tasks). With "
        f"{seeds_a_side(scores)} a side, a per-task interval is coarse: it can only say that the two sets of runs do "
        "or do not separate.",
        "",
        *verdicts_note(scores),
        "",
        *pairwise_table(scores),
        "",
        *_bias_section(scores),
        "## Per task",
        "",
        *per_task_table(scores),
        "",
    ]
    (out / "summary.md").write_text("\n".join(summary))
    return {"figures": written, "scores": scores, "summary": out / "summary.md"}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", nargs="+", help="results folders (searched recursively for run CSVs)")
    parser.add_argument("--out", help="figures folder (default <first results folder>/figures)")
    args = parser.parse_args(argv)
    result = make_all(args.results, args.out)
    print("wrote", ", ".join(result["figures"]), "and", os.fspath(result["summary"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
