"""One aggregate across tasks at the configuration we ship: should a user take AD3 instead of TD3?

    python -m benchmarks.aggregate                        # the [400, 300] arm and control grids
    python -m benchmarks.aggregate --grids arm control --pairs ad3:td3 uad3:ad3 --out benchmarks/results/aggregate
    python -m benchmarks.aggregate --measure-references   # the random policy's returns (references.csv), once

The runs of the preset grids named by ``--grids`` (default ``arm``, RobotArm2-7-v1, and ``control``, Maze1, CartPole,
Pendulum, MountainCar and Acrobot: every [400, 300] grid of the paper's five algorithms), each run read at its
preset's budget: final return (the mean of its last evaluations) and AUC (the mean test return over all of them).

- **Fixed references.** Each task's returns are normalised to two references fixed before the runs are read, so
  that adding a run or an algorithm moves no score: 0 = a uniformly random policy's mean return over 100 evaluation
  episodes (Runout steps, seeded; :func:`random_return`, stored in ``results/aggregate/references.csv``), 1 = the
  best return the env allows where it is known, else a bound from its reward (:data:`UPPER`, each with how it is
  obtained).
- **Tasks as units, families weighed equally.** Per comparison X vs Y and task t, d_t is the difference of the two
  arms' mean normalised scores (or P_t - 0.5, P_t the share of pairs of runs X wins, ties one half). Each env family
  weighs the same, split equally among its tasks (the six RobotArm tasks share one family's weight;
  :func:`benchmarks.verdicts.family_weights`). The statistics: the weighted mean and the weighted IQM of d_t, and
  the weighted mean of P_t. Their 95% intervals: the sign-flip test over every one of the 2^T sign patterns (exact
  under the null that each task's runs are exchangeable between the two arms, equal run counts), inverted
  (:func:`benchmarks.verdicts.flip_interval`). No draws: no rerun of the analysis moves a number.
- **Descriptive.** Per algorithm, the family-weighted IQM of the normalised scores over runs and tasks, and the
  performance profile (the family-weighted share of runs with a normalised score above tau): no interval.

Writes ``aggregate.md``, ``aggregate.csv`` (the comparisons), ``scores.csv`` (every run's scores) and
``performance_profile.png`` into ``--out`` (default ``results/aggregate``).
"""

from __future__ import annotations

import argparse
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

from benchmarks import budgets, plots, verdicts
from benchmarks.presets import LAST, PRESETS, TRAIN_NUM, transitions_per_run

RESULTS = Path(__file__).resolve().parent / "results"
OUT = RESULTS / "aggregate"
REFERENCES = OUT / "references.csv"
#: the grids of the shipped configuration ([400, 300]) with the paper's five algorithms
GRIDS = ("arm", "control")
#: the comparisons: (X, Y) reads "X above Y"
PAIRS = (("ad3", "td3"), ("ad3", "ddpg"), ("uad3", "uddpg"), ("uad3", "ad3"))
#: the measures, by score column
MEASURES = {"final": "final_return", "AUC": "auc_return"}
#: the random policy's episodes and seed
RANDOM_EPISODES, RANDOM_SEED = 100, 0

#: the top reference by env family: (value or None for the planner's maze optimum, how it is obtained)
UPPER: dict[str, tuple[float | None, str]] = {
    "Maze": (
        None,
        "the maze optimum: the greedy return of value iteration on the env's model "
        "(`benchmarks/maze_optimum.py`, `results/maze_optimum.csv`)",
    ),
    "CartPoleContinuous": (
        1000.0,
        "the episode-length maximum: +1 at each of Runout's 1,000 steps; the reward's "
        "distance and average-velocity terms come on top (no finite tight bound: they grow with "
        "how far the cart goes), so scores above 1 are possible",
    ),
    "Pendulum": (
        0.0,
        "each step's reward -(theta^2 + 0.1 theta_dot^2 + 0.001 u^2) is at most 0, reached upright and at rest",
    ),
    "MountainCarContinuous": (
        100.0,
        "the goal's bonus of 100, an upper bound: every step's action costs 0.1 a^2, "
        "so any episode that reaches the flag scores less",
    ),
    "AcrobotContinuous": (
        0.0,
        "an upper bound: -1 per step until the tip swings above the line, 0 at the step "
        "that ends it (envs/acrobot_continuous.py); the true optimum needs some steps and is "
        "below 0",
    ),
    "RobotArm": (
        100.0,
        "an upper bound: each step's reward is at most 1 (the finger in the box) and an evaluation "
        "episode has at most Runout's 100 steps (envs/robot_arm.py)",
    ),
}


def random_return(task: str, episodes: int = RANDOM_EPISODES, seed: int = RANDOM_SEED) -> tuple[float, float]:
    """The mean and standard deviation of a uniformly random policy's return over ``episodes`` evaluation episodes
    (the evaluation env, Runout steps; episode k reset with seed ``seed + k``, actions from a generator of seed
    ``seed``)."""
    import sb3_ad3  # noqa: F401  (registers the AD3 envs)
    from sb3_ad3.envs import make_eval_env

    env = make_eval_env(task)
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    returns = []
    for episode in range(episodes):
        env.reset(seed=seed + episode)
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(rng.uniform(low, high).astype(env.action_space.dtype))
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    env.close()
    return float(np.mean(returns)), float(np.std(returns, ddof=1))


def upper_reference(task: str) -> tuple[float, str]:
    """The task's top reference and how it is obtained (:data:`UPPER`)."""
    value, how = UPPER[verdicts.family(task)]
    if value is None:
        optimum = plots.maze_optimal_return(task)
        if optimum is None:
            raise KeyError(f"no maze optimum for {task}")
        value = optimum
    return float(value), how


def measure_references(tasks: Sequence[str], path: Path = REFERENCES) -> pd.DataFrame:
    """Measure each task's references (:func:`random_return`, :func:`upper_reference`) and write them to ``path``."""
    rows = []
    for task in tasks:
        mean, sd = random_return(task)
        upper, how = upper_reference(task)
        rows.append(
            {
                "task": task,
                "random_return": round(mean, 4),
                "random_sd": round(sd, 4),
                "random_episodes": RANDOM_EPISODES,
                "random_seed": RANDOM_SEED,
                "upper_return": round(upper, 4),
                "upper_how": how,
            }
        )
        print(f"{task}: random {mean:.2f} +/- {sd:.2f}, upper {upper:.2f}")
    table = pd.DataFrame(rows)
    path.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(path, index=False)
    return table


def grid_scores(results: Path, grids: Sequence[str]) -> pd.DataFrame:
    """One row per run of ``grids`` (preset names, folders under ``results``) that reached its task's budget:
    final return (the mean of its last :data:`LAST` evaluations) and AUC (the mean test return over all of them)."""
    rows = []
    for grid in grids:
        preset = PRESETS[grid]
        folder = results / grid
        if not plots.finished_runs(folder):
            continue
        frame = plots.load_results([folder])
        for (algorithm, task, seed), data in frame.groupby(["algorithm", "task", "seed"]):
            if task not in preset.updates:
                continue
            budget = preset.updates[task]
            data = data[data["update"] <= budget].sort_values("update")
            if not budgets.reaches(data, budget):
                continue
            returns = data["eval_return_mean"].to_numpy(dtype=float)
            rows.append(
                {
                    "grid": grid,
                    "algorithm": algorithm,
                    "task": task,
                    "seed": int(seed),
                    "updates": budget,
                    "final_return": float(returns[-LAST:].mean()),
                    "auc_return": float(returns.mean()),
                }
            )
    return pd.DataFrame(rows, columns=["grid", "algorithm", "task", "seed", "updates", "final_return", "auc_return"])


def normalise(scores: pd.DataFrame, references: pd.DataFrame) -> pd.DataFrame:
    """``scores`` with ``final_score`` and ``auc_score``: (return - random) / (upper - random), per task."""
    refs = references.set_index("task")
    low = scores["task"].map(refs["random_return"])
    span = scores["task"].map(refs["upper_return"]) - low
    if low.isna().any():
        missing = sorted(set(scores.loc[low.isna(), "task"]))
        raise KeyError(f"no references for {missing}: run --measure-references")
    out = scores.copy()
    for name, column in MEASURES.items():
        out[f"{name.lower()}_score"] = (out[column] - low) / span
    return out


def _per_task(
    scores: pd.DataFrame, x: str, y: str, column: str
) -> tuple[list[str], list[np.ndarray], list[np.ndarray]]:
    tasks, xs, ys = [], [], []
    for task in dict.fromkeys(scores["task"]):
        data = scores[scores["task"] == task]
        a, b = verdicts.values(data, x, column), verdicts.values(data, y, column)
        if a.size >= 2 and b.size >= 2:
            tasks.append(task)
            xs.append(a)
            ys.append(b)
    return tasks, xs, ys


def compare(scores: pd.DataFrame, x: str, y: str, column: str) -> dict[str, object]:
    """X vs Y on the normalised ``column`` across the tasks both ran: the weighted mean and IQM of the per-task
    differences of means and the weighted mean of per-task P(X > Y), each with its flip-test interval and word."""
    tasks, xs, ys = _per_task(scores, x, y, column)
    weights = verdicts.family_weights(tasks)
    d = np.array([a.mean() - b.mean() for a, b in zip(xs, ys, strict=True)])
    shares = np.array([float(verdicts.share_above(a, b)) for a, b in zip(xs, ys, strict=True)])
    mean = verdicts.flip_interval(d, weights, "mean")
    iqm = verdicts.flip_interval(d, weights, "iqm")
    point, low, high = verdicts.flip_interval(shares - 0.5, weights, "mean")
    p = verdicts.Interval(point + 0.5, low + 0.5, high + 0.5, "sign-flip", center=0.5)
    seeds = sorted({(a.size, b.size) for a, b in zip(xs, ys, strict=True)})
    return {
        "tasks": tasks,
        "weights": weights,
        "d": d,
        "shares": shares,
        "seeds": seeds,
        "equal_seeds": all(a == b for a, b in seeds),
        "iqm": iqm,
        "mean": mean,
        "p_improve": p,
        "p_value": float(verdicts.flip_pvalues(d, weights, "mean")),
    }


def descriptive_levels(scores: pd.DataFrame, algorithms: Sequence[str], column: str) -> dict[str, float]:
    """Per algorithm, the family-weighted IQM of the normalised ``column`` over its runs and tasks (each run weighs
    its task's family weight over the task's runs). Descriptive: no interval."""
    tasks = list(dict.fromkeys(scores["task"]))
    task_weight = dict(zip(tasks, verdicts.family_weights(tasks), strict=True))
    levels = {}
    for algorithm in algorithms:
        data = scores[scores["algorithm"] == algorithm]
        if data.empty:
            continue
        runs = data.groupby("task")["seed"].transform("count")
        weights = data["task"].map(task_weight) / runs
        levels[algorithm] = float(verdicts.weighted_iqm(data[column].to_numpy(), weights.to_numpy()))
    return levels


def profile(scores: pd.DataFrame, algorithm: str, column: str, taus: np.ndarray) -> np.ndarray:
    """The family-weighted share of ``algorithm``'s runs with a normalised ``column`` above each tau."""
    tasks = list(dict.fromkeys(scores["task"]))
    task_weight = dict(zip(tasks, verdicts.family_weights(tasks), strict=True))
    data = scores[scores["algorithm"] == algorithm]
    weights = (data["task"].map(task_weight) / data.groupby("task")["seed"].transform("count")).to_numpy()
    weights = weights / weights.sum()
    above = data[column].to_numpy()[None, :] > taus[:, None]
    return (above * weights[None, :]).sum(axis=1)


def profile_figure(scores: pd.DataFrame, algorithms: Sequence[str], out: Path, name: str = "performance_profile.png"):
    """Performance profiles of the normalised final and AUC scores, family-weighted (descriptive)."""
    columns = [(f"{m.lower()}_score", m) for m in MEASURES]
    high = max(1.05, float(np.nanmax(scores[[c for c, _ in columns]].to_numpy())) + 0.05)
    taus = np.linspace(-0.1, high, 300)
    fig, axes = plt.subplots(1, len(columns), figsize=(11, 4.0), sharey=True)
    for ax, (column, label) in zip(axes, columns, strict=True):
        for algorithm in algorithms:
            if not (scores["algorithm"] == algorithm).any():
                continue
            ax.plot(
                taus,
                profile(scores, algorithm, column, taus),
                color=plots.COLORS.get(algorithm, "k"),
                lw=1.8,
                label=plots.LABELS.get(algorithm, algorithm),
            )
        ax.axvline(0.0, color="k", lw=0.6, ls=":")
        ax.axvline(1.0, color="k", lw=0.6, ls=":")
        ax.set_xlabel(f"normalised {label} score tau (0 = random policy, 1 = best return allowed)")
        ax.set_title(f"{label}: family-weighted share of runs above tau", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("share of runs (each env family weighs the same)")
    axes[0].legend(fontsize=8)
    plots.save_figure(fig, out / name)
    return name


def _word(interval: tuple[float, float, float]) -> str:
    return verdicts.word([verdicts.side(interval)])


def _cell(interval: tuple[float, float, float], digits: int = 3) -> str:
    return f"{interval[0]:+.{digits}f} [{interval[1]:+.{digits}f}, {interval[2]:+.{digits}f}]"


def _p_cell(interval: tuple[float, float, float]) -> str:
    return f"{interval[0]:.2f} [{interval[1]:.2f}, {interval[2]:.2f}]"


def make_page(
    results: Path = RESULTS,
    grids: Sequence[str] = GRIDS,
    pairs: Sequence[tuple[str, str]] = PAIRS,
    out: Path = OUT,
    references: Path = REFERENCES,
) -> pd.DataFrame:
    """Write the aggregate page, its CSVs and figure; return the comparisons."""
    out.mkdir(parents=True, exist_ok=True)
    refs = pd.read_csv(references)
    scores = normalise(grid_scores(results, grids), refs)
    scores.to_csv(out / "scores.csv", index=False)
    algorithms = [a for a in plots.ORDER if a in set(scores["algorithm"])]
    tasks = list(dict.fromkeys(scores["task"]))
    weights = dict(zip(tasks, verdicts.family_weights(tasks), strict=True))
    seeds = scores.groupby(["algorithm", "task"])["seed"].nunique()
    seed_text = f"{seeds.min()}" if seeds.min() == seeds.max() else f"{seeds.min()}-{seeds.max()}"
    rows, table = [], []
    for x, y in pairs:
        for measure in MEASURES:
            column = f"{measure.lower()}_score"
            result = compare(scores, x, y, column)
            label = f"{plots.LABELS[x]} vs {plots.LABELS[y]}"
            for statistic, interval in (
                ("IQM of d_t", result["iqm"]),
                ("mean of d_t", result["mean"]),
                ("P(X > Y)", result["p_improve"]),
            ):
                rows.append(
                    {
                        "x": x,
                        "y": y,
                        "measure": measure,
                        "statistic": statistic,
                        "point": interval[0],
                        "low": interval[1],
                        "high": interval[2],
                        "word": _word(interval),
                        "tasks": len(result["tasks"]),
                        "seeds": ";".join(f"{a}/{b}" for a, b in result["seeds"]),
                    }
                )
            table.append(
                {
                    "X vs Y": label,
                    "measure": measure,
                    "IQM of d_t [95%]": _cell(result["iqm"]),
                    "word (IQM)": _word(result["iqm"]),
                    "mean of d_t [95%]": _cell(result["mean"]),
                    "word (mean)": _word(result["mean"]),
                    "P(X > Y) [95%]": _p_cell(result["p_improve"]),
                    "word (P)": _word(result["p_improve"]),
                    "tasks X > Y": f"{int((result['d'] > 0).sum())} of {len(result['d'])}",
                }
            )
    comparisons = pd.DataFrame(rows)
    comparisons.to_csv(out / "aggregate.csv", index=False)
    decided = comparisons[comparisons["word"] != "not established"]
    short = (
        "Decided at this setting: "
        + "; ".join(
            f"{plots.LABELS[r.x]} {'above' if r.word == 'reproduced' else 'below'} {plots.LABELS[r.y]} in {r.measure} "
            f"({r.statistic}: {r.point:+.3f} [{r.low:+.3f}, {r.high:+.3f}])"
            if r.statistic != "P(X > Y)"
            else f"{plots.LABELS[r.x]} {'above' if r.word == 'reproduced' else 'below'} {plots.LABELS[r.y]} in "
            f"{r.measure} (P(X > Y) {r.point:.2f} [{r.low:.2f}, {r.high:.2f}])"
            for r in decided.itertuples()
        )
        + ". Every other comparison and statistic is not established."
        if len(decided)
        else "No comparison is decided at this setting."
    )
    figure = profile_figure(scores, algorithms, out)
    budget_text = ", ".join(
        f"{task.split('/')[-1]} {PRESETS[g].updates[task]:,} ({PRESETS[g].updates[task] / TRAIN_NUM[task]:.1%})"
        for g in grids
        for task in PRESETS[g].updates
        if task in tasks
    )
    first = next(g for g in grids if PRESETS[g].updates)
    some_task = next(iter(PRESETS[first].updates))
    env_kind, env_n = transitions_per_run(PRESETS[first], "ad3", some_task)
    model_kind, model_n = transitions_per_run(PRESETS[first], "uad3", some_task)
    calibration = verdicts.aggregate_calibration(int(seeds.min()))
    lines = [
        "# Should I use AD3 instead of TD3? One aggregate at the configuration we ship",
        "",
        f"**Setting.** The grids {', '.join(f'`{g}`' for g in grids)}: width [400, 300] (the YAMLs' networks), "
        f"{seed_text} seeds per algorithm and task, {len(tasks)} tasks. Updates per run (share of Table 1's "
        f"Train_num): {budget_text}. {len(scores)} runs.",
        "",
        f"**Data regime.** Per 20,000-update run, DDPG, TD3 and AD3 learn from {env_n:,} {env_kind} transitions "
        f"that one agent collects; UAD3 and UDDPG from {model_n:,} {model_kind} transitions, 200 fresh states per "
        f"update drawn over the whole state box and stepped through the env's model: about {model_n / env_n:.0f} "
        "times more, from states the one agent may never reach. A comparison of UAD3 with AD3 compares these data "
        "sources as much as the algorithms; UAD3 against UDDPG and AD3 against TD3 or DDPG compare like with like.",
        "",
        "## Answer",
        "",
        f"**In short.** {short}",
        "",
        "Per task t, d_t = the mean normalised score of X's runs - that of Y's. Over the tasks: the family-weighted "
        "IQM and mean of d_t, and the family-weighted mean of per-task P(X > Y) (the share of pairs of runs X "
        "wins, ties one half; 0.5 = no difference). 95% intervals: the inversion of the exact sign-flip test over "
        f"tasks (all 2^{len(tasks)} = {2 ** len(tasks):,} sign patterns). Words: reproduced = the interval lies "
        "above 0 (0.5 for P), contradicted = below, not established = it contains it. No margin of equivalence "
        "was set before these runs, so no row can say that X does as well as Y: an undecided row says only what "
        "its interval still allows.",
        "",
        *verdicts.markdown_table(table, list(table[0])),
        "",
    ]
    for x, y in pairs:
        for measure in MEASURES:
            row = comparisons[(comparisons["x"] == x) & (comparisons["y"] == y) & (comparisons["measure"] == measure)]
            iqm = row[row["statistic"] == "IQM of d_t"].iloc[0]
            if iqm["word"] == "not established":
                lines.append(
                    f"- {plots.LABELS[x]} vs {plots.LABELS[y]}, {measure}: not established; the IQM's interval "
                    f"allows from {abs(iqm['low']):.3f} {'worse' if iqm['low'] < 0 else 'better'} to "
                    f"{abs(iqm['high']):.3f} {'better' if iqm['high'] > 0 else 'worse'} (in units of the span "
                    "from a random policy to the best return allowed)."
                )
    lines += [
        "",
        "## Per task: the differences the aggregate weighs",
        "",
        "d_t of the normalised final score and of the AUC score per task, and each task's weight.",
        "",
    ]
    per_task = []
    for task in tasks:
        entry = {"task": task, "family": verdicts.family(task), "weight": f"{weights[task]:.4f}"}
        for x, y in pairs:
            data = scores[scores["task"] == task]
            for measure in MEASURES:
                column = f"{measure.lower()}_score"
                a, b = verdicts.values(data, x, column), verdicts.values(data, y, column)
                value = a.mean() - b.mean() if a.size and b.size else np.nan
                entry[f"{plots.LABELS[x]} - {plots.LABELS[y]} ({measure})"] = f"{value:+.3f}"
        per_task.append(entry)
    lines += [*verdicts.markdown_table(per_task, list(per_task[0])), ""]
    levels = {m: descriptive_levels(scores, algorithms, f"{m.lower()}_score") for m in MEASURES}
    lines += [
        "## Levels (descriptive)",
        "",
        "Per algorithm, the family-weighted IQM of its normalised scores over runs and tasks (each run weighs its "
        "task's weight over the task's runs). Descriptive: no interval, since a level across 11 heterogeneous tasks "
        "has no calibrated interval at 3 seeds; the comparisons above carry the inference.",
        "",
        *verdicts.markdown_table(
            [
                {
                    "algorithm": plots.LABELS[a],
                    **{f"IQM of normalised {m} score": f"{levels[m][a]:.3f}" for m in MEASURES},
                }
                for a in algorithms
            ],
            ["algorithm", *(f"IQM of normalised {m} score" for m in MEASURES)],
        ),
        "",
        f"Figure: `{figure}`, the performance profiles: the family-weighted share of runs whose normalised score "
        "is above tau (descriptive).",
        "",
        "## Fixed references",
        "",
        "score = (return - random) / (best - random), per task, from `references.csv` (measured once; a new run or "
        f"algorithm moves no score). random = the mean return of a uniformly random policy over {RANDOM_EPISODES} "
        f"evaluation episodes (Runout steps, episode k reset with seed {RANDOM_SEED} + k, actions from a generator "
        f"of seed {RANDOM_SEED}; `python -m benchmarks.aggregate --measure-references`).",
        "",
        *verdicts.markdown_table(
            [
                {
                    "task": r.task,
                    "random (0)": f"{r.random_return:.2f} +/- {r.random_sd:.2f}",
                    "best (1)": f"{r.upper_return:.2f}",
                    "how the best is obtained": r.upper_how,
                }
                for r in refs[refs["task"].isin(tasks)].itertuples()
            ],
            ["task", "random (0)", "best (1)", "how the best is obtained"],
        ),
        "",
        "## Weights",
        "",
        f"Each env family weighs 1/{len(set(map(verdicts.family, tasks)))}, split equally among its tasks: "
        + "; ".join(
            f"{fam} {sum(1 for t in tasks if verdicts.family(t) == fam)} task(s), "
            f"{weights[next(t for t in tasks if verdicts.family(t) == fam)]:.4f} each"
            for fam in dict.fromkeys(map(verdicts.family, tasks))
        )
        + ". So the six arms weigh together what one other task does, and do not outvote the other five.",
        "",
        "## Why this procedure, and how often it misleads",
        "",
        "The tasks are the units: their d_t are independent, and under no difference each task's runs are "
        "exchangeable between the two arms (equal run counts), so d_t is symmetric about 0 and every sign pattern "
        "is equally likely. The flip test is then exact whatever the tasks' distributions; its inversion gives the "
        "interval. A bootstrap over the seeds within tasks would not hold its level at 3 seeds (the percentile "
        f"bootstrap separated two identical algorithms in {verdicts.BOOTSTRAP_RATE_3_SEEDS:.1%} of simulated cases "
        "on one task at 3 seeds a side). Simulated here "
        f"(`benchmarks.verdicts.aggregate_calibration`, {len(verdicts.SIMULATED_TASKS)} tasks with these "
        f"weights, {int(seeds.min())} runs a side, seed {verdicts.SEED}): the share of no-difference cases "
        "whose interval excludes 0 (Monte-Carlo standard error), and the power at a one-SD difference on every task.",
        "",
        *verdicts.markdown_table(
            [
                {
                    "statistic": r.procedure.replace("aggregate ", ""),
                    "data": r.distribution,
                    "replications": f"{r.replications:,}",
                    "false separation": f"{r.false_separation:.1%} (+/- {r.mc_error:.1%})",
                    "power at 1 SD": "-" if np.isnan(r.power_1sd) else f"{r.power_1sd:.0%}",
                }
                for r in calibration.itertuples()
            ],
            ["statistic", "data", "replications", "false separation", "power at 1 SD"],
        ),
        "",
        "Tasks with unequal run counts make the flip test approximate; "
        + (
            "here every comparison has equal counts on every task."
            if all(compare(scores, x, y, "final_score")["equal_seeds"] for x, y in pairs)
            else "some comparisons here have them (see `aggregate.csv`)."
        ),
        "",
    ]
    (out / "aggregate.md").write_text("\n".join(lines))
    return comparisons


def _pair(text: str) -> tuple[str, str]:
    x, y = text.split(":")
    return x, y


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", default=str(RESULTS), help="folder holding the presets' results folders")
    parser.add_argument("--grids", nargs="+", default=list(GRIDS), help="preset grids to aggregate")
    parser.add_argument("--pairs", nargs="+", type=_pair, default=list(PAIRS), help="comparisons X:Y")
    parser.add_argument("--out", default=str(OUT), help="output folder (default results/aggregate)")
    parser.add_argument("--references", default=str(REFERENCES), help="the references CSV")
    parser.add_argument("--measure-references", action="store_true", help="measure the random returns first")
    args = parser.parse_args(argv)
    if args.measure_references:
        tasks = list(dict.fromkeys(t for g in args.grids for t in PRESETS[g].updates))
        measure_references(tasks, Path(args.references))
    comparisons = make_page(Path(args.results), args.grids, args.pairs, Path(args.out), Path(args.references))
    print(comparisons.to_string(index=False))
    print(f"wrote aggregate.md, aggregate.csv, scores.csv and performance_profile.png in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
