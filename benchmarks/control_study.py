"""Figs. 2(a), 4, 5 and 7(c) at the networks we ship ([400, 300]): the ``control`` preset's verdicts.

    python -m benchmarks.control_study        # tables and figures in benchmarks/results/control/figures

The paper's claims, each judged on the runs of one task (final return: mean of the last evaluations; AUC: mean test
return over all evaluations, the "faster"; late jitter: the medium study's stability measure, mean absolute change
of the test return between consecutive evaluations over the second half of the run, as a share of the task's
return range):

- Fig. 2(a): on Maze1, AD3 converges faster (AUC) than DDPG and TD3;
- Fig. 4: on CartPole, UAD3 and AD3 converge faster (AUC) and more stably (lower late jitter) than DDPG and TD3, and
  move the cart faster (average velocity) and farther (distance) at the end;
- Fig. 5: UAD3 and AD3 beat DDPG and TD3 (final return) on Pendulum, Acrobot and MountainCar, and UAD3 beats UDDPG;
  "the advantages" of Fig. 4 carried over, also faster (AUC) than DDPG and TD3;
  on MountainCar, how many seeds of each algorithm ever reach the flag in a test episode (given beside its return
  verdicts: without the flag, MountainCar's returns differ by the action cost alone);
- Figs. 4 and 5, "UAD3 is even better than UDDPG in higher convergence speed, converged average reward, and
  stability": on CartPole, Pendulum, Acrobot and MountainCar, UAD3 above UDDPG in final return, AUC and (lower)
  late jitter, one verdict each;
- Fig. 7(c): Pendulum's value estimates converge: on the shared IID states and on the greedy-visited states, the
  estimate settles (it drifts by less than :data:`SETTLED` of its final level over the second half of the run) and
  meets its Monte-Carlo truth (within :data:`MATCHED` of it at the end). Both shares are our choice, and so is
  the reading: the paper says only that the curves show Lemma 1's converged value function.

TD3 keeps its own policy delay of 2 (the YAMLs' TD3 entries) where our AD3, UAD3 and UDDPG update the actor every
update (Algorithm 1 as written), so "faster than TD3" may be the delay's. With the ``delay`` preset's runs (TD3 at
policy delay 1, ``td3-delay1``, on Pendulum, Acrobot and Maze1), a section judges the same claims against it, and
TD3 at delay 1 against TD3 at its own 2.

Per finished task, a table of each seed's best evaluation and final return shows the runs that learned and fell back.

A task with fewer finished seeds of some algorithm than the preset runs gets its verdicts marked provisional.

Maze1's and CartPole's claims are judged on the ``medium`` preset's runs ([64, 64]) too, beside the control
preset's, at the control preset's budgets (Maze1: the medium runs' first 20,000 of their 30,000 updates; CartPole:
30,000 in both), so that the table says where the width changes a verdict. Words and intervals:
:mod:`benchmarks.verdicts`.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import plots, verdicts
from benchmarks.presets import DELAY_TASKS, PAPER_ALGORITHMS, PRESETS
from benchmarks.verdicts import complete, difference, fmt, markdown_table, mean_interval, side, values, word

MAZE1, CARTPOLE = "AD3/Maze1-v1", "AD3/CartPoleContinuous-v0"
PENDULUM, ACROBOT, MOUNTAINCAR = "Pendulum-v1", "AD3/AcrobotContinuous-v0", "MountainCarContinuous-v0"
#: our choice: an estimate has settled when it drifts by less than this share of its final level over the second
#: half of the run
SETTLED = 0.10
#: our choice: an estimate meets its Monte-Carlo truth when it is within this share of it at the end
MATCHED = 0.10
#: the state sets of Fig. 7(c): (column prefix, label)
VALUE_SETS = (("iid_", "IID model states"), ("visited_", "greedy-visited states"))


def _final(data: pd.DataFrame, column: str) -> float:
    """The mean of the last evaluations' ``column`` that measured it (:func:`benchmarks.plots.last_measured`)."""
    return plots.last_measured(data, column)


def _drift(data: pd.DataFrame, column: str) -> float:
    """The least-squares change of ``column`` over the second half of the run, as a share of its final level."""
    if column not in data or data[column].isna().all():
        return float("nan")
    x, y = data["update"].to_numpy(dtype=float), data[column].to_numpy(dtype=float)
    late = x >= x.max() / 2
    if late.sum() < 3:
        return float("nan")
    change = np.polyfit(x[late], y[late], 1)[0] * (x.max() - x[late].min())
    return float(abs(change) / max(abs(_final(data, column)), 1e-12))


def control_scores(
    folder: Path, updates: dict[str, int], ranges: dict[str, tuple[float, float]] | None = None
) -> pd.DataFrame:
    """One row per finished run of the tasks in ``updates`` (those that reached their task's budget) under
    ``folder``: :func:`benchmarks.plots.run_scores`'s columns (``ranges``: the return range per task that the
    late jitter is a share of, default the range of the task's evaluations read here), and

    - ``best_return``, ``best_update``: the run's best evaluation and the update at which it came first;
    - ``flag_ever``, ``flag_first_update``, ``final_terminated``: whether any test episode ended by the task's own
      termination (MountainCar: reached the flag), the first update at which one did, and the share of the last
      evaluations' episodes that did (runs without ``eval_terminated``: NaN);
    - per state set of :data:`VALUE_SETS`, ``<set>drift`` (:func:`_drift` of the estimate) and ``<set>error``
      (|estimate - true| / |true| at the end)."""
    if not plots.finished_runs(folder):
        return pd.DataFrame()
    frame = plots.load_results([folder])
    frame = frame[frame["task"].isin(list(updates))]
    frame = frame[frame["update"] <= frame["task"].map(updates)]
    whole = frame.groupby(["algorithm", "task", "seed"])["update"].transform("max") == frame["task"].map(updates)
    frame = frame[whole]
    if frame.empty:
        return pd.DataFrame()
    scores = plots.run_scores(frame, ranges)
    extra = []
    for (algorithm, task, seed), data in frame.groupby(["algorithm", "task", "seed"]):
        data = data.sort_values("update")
        returns = data["eval_return_mean"].to_numpy(dtype=float)
        row = {
            "algorithm": algorithm,
            "task": task,
            "seed": seed,
            "best_return": float(returns.max()),
            "best_update": float(data["update"].to_numpy()[returns.argmax()]),
        }
        if "eval_terminated" in data and data["eval_terminated"].notna().any():
            reached = data["eval_terminated"].to_numpy(dtype=float) > 0
            row.update(
                flag_ever=bool(reached.any()),
                final_terminated=_final(data, "eval_terminated"),
                flag_first_update=float(data["update"].to_numpy()[reached][0]) if reached.any() else np.nan,
            )
        for prefix, _ in VALUE_SETS:
            # the estimate at the evaluations that measured its truth (all of them, unless the preset has
            # truth_every), so that both describe the same states
            truth_column = f"{prefix}q_true"
            measured = data[data[truth_column].notna()] if truth_column in data else data
            estimate, truth = _final(measured, f"{prefix}q_estimate"), _final(measured, truth_column)
            row[f"{prefix}drift"] = _drift(data, f"{prefix}q_estimate")
            row[f"{prefix}error"] = abs(estimate - truth) / max(abs(truth), 1e-12)
        extra.append(row)
    return scores.merge(pd.DataFrame(extra), on=["algorithm", "task", "seed"], how="left")


def pairs_claim(
    xs: Sequence[str], ys: Sequence[str], column: str, label: str, lower_is_better: bool = False
) -> Callable[[pd.DataFrame], tuple[str, str]]:
    """A claim that every algorithm of ``xs`` is above every one of ``ys`` in ``column`` (below, with
    ``lower_is_better``)."""

    def judge(scores: pd.DataFrame) -> tuple[str, str]:
        sides, parts = [], []
        for x in xs:
            for y in ys:
                d = difference(scores, x, y, column)
                sides.append(-side(d) if lower_is_better else side(d))
                parts.append(f"{plots.LABELS[x]} - {plots.LABELS[y]} {fmt(d, 3 if max(map(abs, d)) < 1 else 1)}")
        levels = ", ".join(f"{plots.LABELS[a]} {values(scores, a, column).mean():.3g}" for a in (*xs, *ys))
        return word(sides), f"{label}: {levels}; " + "; ".join(parts)

    return judge


def with_flag(judge: Callable[[pd.DataFrame], tuple[str, str]]) -> Callable[[pd.DataFrame], tuple[str, str]]:
    """MountainCar's return claims, with how many seeds reached the flag, and what the parts test: between
    algorithms none of whose seeds reached the flag, returns near 0 differ by the action cost alone (-0.1 a^2 per
    step), so a part comparing two of them says how hard each pushes, not whether it reaches the goal."""

    def judge_with_flag(scores: pd.DataFrame) -> tuple[str, str]:
        verdict, numbers = judge(scores)
        if "flag_ever" not in scores or scores["flag_ever"].isna().all():
            return verdict, numbers + " (the flag not measured)"
        measured = scores.dropna(subset=["flag_ever"])
        reached = measured[measured["flag_ever"].astype(bool)]
        if reached.empty:
            return verdict, numbers + (
                " (no seed of any algorithm reached the flag: the returns differ by the action cost alone, and no "
                "part tests the goal)"
            )
        present = [a for a in plots.ORDER if a in set(measured["algorithm"])]
        counts = ", ".join(
            f"{plots.LABELS[a]} {int(measured[measured['algorithm'] == a]['flag_ever'].sum())}" for a in present
        )
        never = [plots.LABELS[a] for a in present if not measured[measured["algorithm"] == a]["flag_ever"].any()]
        note = (
            f"; no {', '.join(never[:-1])} or {never[-1]} seed reached it, so between them the returns differ by the "
            "action cost alone: a part comparing two of them tests how hard each pushes, not the goal"
            if len(never) >= 2
            else ""
        )
        return verdict, numbers + f" (seeds that ever reached the flag: {counts}{note})"

    return judge_with_flag


def _below_claim(
    column: str, threshold: float, measure: str, bias: bool = False
) -> Callable[[pd.DataFrame], tuple[str, str]]:
    """A claim that every algorithm's ``<set>column`` lies below ``threshold`` on both state sets of
    :data:`VALUE_SETS` (the mean over seeds, with its interval; with ``bias``, each algorithm's final bias too)."""

    def judge(scores: pd.DataFrame) -> tuple[str, str]:
        sides, parts = [], []
        for prefix, label in VALUE_SETS:
            cells = []
            for algorithm in PAPER_ALGORITHMS:
                point, low, high = mean_interval(values(scores, algorithm, f"{prefix}{column}"))
                sides.append(side((threshold - point, threshold - high, threshold - low)))
                extra = f" (bias {values(scores, algorithm, f'final_bias_{prefix[:-1]}').mean():+.2f})" if bias else ""
                cells.append(f"{plots.LABELS[algorithm]} {point:.2f} [{low:.2f}, {high:.2f}]{extra}")
            parts.append(f"{label}: " + ", ".join(cells))
        return word(sides), f"{measure} (below {threshold:.2f}): " + "; ".join(parts)

    return judge


#: Fig. 7(c), first half: every algorithm's estimate drifts by less than SETTLED over the second half of the run
settle_claim = _below_claim("drift", SETTLED, "drift of the estimate over the 2nd half / final estimate")
#: Fig. 7(c), second half: every algorithm's final estimate is within MATCHED of its Monte-Carlo truth
match_claim = _below_claim("error", MATCHED, "abs(estimate - true) / abs(true) at the end", bias=True)


FAST, BASELINES = ("uad3", "ad3"), ("ddpg", "td3")
JITTER = "late jitter (lower is stabler)"
#: the paper's claims: (figure, claim, task, judge); MountainCar's get the flag count (:func:`with_flag`)
CLAIMS: tuple[tuple[str, str, str, Callable[[pd.DataFrame], tuple[str, str]]], ...] = (
    ("2(a)", "AD3 converges faster than DDPG and TD3", MAZE1, pairs_claim(("ad3",), BASELINES, "auc_return", "AUC")),
    (
        "4(a)",
        "UAD3 and AD3 converge faster than DDPG and TD3",
        CARTPOLE,
        pairs_claim(FAST, BASELINES, "auc_return", "AUC"),
    ),
    (
        "4(a)",
        "UAD3 and AD3 converge more stably than DDPG and TD3",
        CARTPOLE,
        pairs_claim(FAST, BASELINES, "late_jitter", JITTER, lower_is_better=True),
    ),
    (
        "4(b)",
        "UAD3 and AD3 move the cart faster",
        CARTPOLE,
        pairs_claim(FAST, BASELINES, "final_info_average_velocity", "final average velocity"),
    ),
    (
        "4(c)",
        "UAD3 and AD3 move the cart farther",
        CARTPOLE,
        pairs_claim(FAST, BASELINES, "final_info_distance", "final distance"),
    ),
    ("4(a)", "UAD3 beats UDDPG", CARTPOLE, pairs_claim(("uad3",), ("uddpg",), "final_return", "final")),
    *(
        (figure, claim, task, judge)
        for task, figure in ((PENDULUM, "5(a)"), (ACROBOT, "5(b)"), (MOUNTAINCAR, "5(c)"))
        for claim, judge in (
            ("UAD3 and AD3 beat DDPG and TD3", pairs_claim(FAST, BASELINES, "final_return", "final")),
            ("UAD3 and AD3 converge faster than DDPG and TD3", pairs_claim(FAST, BASELINES, "auc_return", "AUC")),
            ("UAD3 beats UDDPG", pairs_claim(("uad3",), ("uddpg",), "final_return", "final")),
        )
    ),
    # "From Figs. 4 and 5, we see that UAD3 is even better than UDDPG in higher convergence speed, converged
    # average reward, and stability": the speed and stability parts (the reward part is the row above)
    *(
        (figure, claim, task, judge)
        for task, figure in ((CARTPOLE, "4(a)"), (PENDULUM, "5(a)"), (ACROBOT, "5(b)"), (MOUNTAINCAR, "5(c)"))
        for claim, judge in (
            ("UAD3 converges faster than UDDPG", pairs_claim(("uad3",), ("uddpg",), "auc_return", "AUC")),
            (
                "UAD3 converges more stably than UDDPG",
                pairs_claim(("uad3",), ("uddpg",), "late_jitter", JITTER, lower_is_better=True),
            ),
        )
    ),
    ("7(c)", "Pendulum's value estimates converge (settle)", PENDULUM, settle_claim),
    ("7(c)", "... to their Monte-Carlo truth (our reading of Lemma 1's converged value)", PENDULUM, match_claim),
)


def verdict_rows(scores: pd.DataFrame, tasks: Sequence[str] | None = None, seeds: int = 3) -> list[dict[str, str]]:
    """One row per claim (of ``tasks``, default all): figure, claim, task, verdict and numbers, or "pending"; a
    verdict with fewer than ``seeds`` finished runs of some algorithm is marked provisional."""
    rows = []
    for figure, claim, task, judge in CLAIMS:
        if tasks is not None and task not in tasks:
            continue
        data = scores[scores["task"] == task] if not scores.empty else scores
        if data.empty or not complete(data):
            verdict, numbers = "pending", "runs not finished"
        else:
            verdict, numbers = (with_flag(judge) if task == MOUNTAINCAR else judge)(data)
            counts = data.groupby("algorithm")["seed"].nunique()
            if counts.min() < seeds:
                verdict += " (provisional)"
                numbers = (
                    f"provisional: {', '.join(f'{plots.LABELS[a]} {n}' for a, n in counts.items())} seeds; {numbers}"
                )
        rows.append({"figure": figure, "claim": claim, "task": task, "verdict": verdict, "numbers": numbers})
    return sorted(rows, key=lambda row: row["figure"])  # stable: the claims of a figure in CLAIMS' order


DELAYED = "td3-delay1"


def delay_rows(scores: pd.DataFrame, delayed: pd.DataFrame) -> list[dict[str, str]]:
    """The "faster than TD3" and "beat TD3" claims of :data:`DELAY_TASKS` against TD3 at policy delay 1
    (``delayed``: the ``delay`` preset's scores), and TD3 at delay 1 against TD3 at 2 (``scores``: the control
    preset's), in AUC and final return; "pending" until both presets have the task's runs, "provisional" while
    TD3 at delay 1 has fewer seeds than the preset runs."""
    seeds = len(PRESETS["delay"].seeds)
    rows = []
    for task in DELAY_TASKS:
        subjects = ("ad3",) if task == MAZE1 else FAST  # Fig. 2(a) is AD3's alone
        data = pd.concat([s[s["task"] == task] for s in (scores, delayed) if not s.empty])
        ready = not data.empty and complete(data, (*subjects, "td3", DELAYED))
        for column, label in (("auc_return", "AUC"), ("final_return", "final")):
            for claim, judge in (
                (
                    f"{' and '.join(plots.LABELS[a] for a in subjects)} above TD3 at policy delay 1 ({label})",
                    pairs_claim(subjects, (DELAYED,), column, label),
                ),
                (
                    f"TD3 at policy delay 1 above TD3 at its own 2 ({label})",
                    pairs_claim((DELAYED,), ("td3",), column, label),
                ),
            ):
                verdict, numbers = judge(data) if ready else ("pending", "runs not finished")
                done = data[data["algorithm"] == DELAYED]["seed"].nunique() if ready else seeds
                if done < seeds:
                    verdict, numbers = f"{verdict} (provisional)", f"TD3 at delay 1: {done} seeds; {numbers}"
                rows.append({"task": task, "claim": claim, "verdict": verdict, "numbers": numbers})
    return rows


def flag_table(scores: pd.DataFrame) -> list[str]:
    """MountainCar: per algorithm, the seeds whose greedy policy ever reached the flag in a test episode (of the
    runs that measured it: ``eval_terminated``)."""
    data = scores[scores["task"] == MOUNTAINCAR] if not scores.empty else scores
    if data.empty:
        return ["MountainCar: runs not finished."]
    if "flag_ever" not in data or data["flag_ever"].isna().all():
        return ["MountainCar: the runs did not record whether a test episode reached the flag (`eval_terminated`)."]
    rows = []
    for algorithm in [a for a in plots.ORDER if a in set(data["algorithm"])]:
        runs = data[data["algorithm"] == algorithm]
        measured = runs.dropna(subset=["flag_ever"])
        unmeasured = f" ({len(runs) - len(measured)} more not measured)" if len(measured) < len(runs) else ""
        first, share = measured["flag_first_update"].dropna(), measured["final_terminated"].mean()
        reached = (
            f"{int(measured['flag_ever'].astype(bool).sum())} of {len(measured)}{unmeasured}"
            if len(measured)
            else f"not measured ({len(runs)} runs)"
        )
        rows.append(
            {
                "algorithm": plots.LABELS[algorithm],
                "seeds that ever reach the flag": reached,
                "first update it does (per such seed)": ", ".join(f"{int(u):,}" for u in sorted(first)) or "-",
                "share of the last evaluations' episodes at the flag": f"{share:.2f}",
                "final return": f"{runs['final_return'].mean():.1f}",
            }
        )
    lines = markdown_table(rows, list(rows[0]))
    measured = data.dropna(subset=["flag_ever"])
    if not measured["flag_ever"].astype(bool).any():
        every = "" if len(measured) == len(data) else f" (of the {len(measured)} runs that measured it)"
        lines += ["", f"No algorithm's greedy policy ever reached the flag in a test episode, in any seed{every}."]
    return lines


def seed_table(scores: pd.DataFrame, task: str) -> list[str]:
    """Per algorithm and seed of ``task``: best evaluation / final return, so that a seed that learned and then
    fell back, which the means hide, shows."""
    data = scores[scores["task"] == task] if not scores.empty else scores
    if data.empty:
        return []
    digits = 0 if data["final_return"].abs().max() >= 100 else 1
    seeds = sorted(data["seed"].unique())
    rows = []
    for algorithm in [a for a in plots.ORDER if a in set(data["algorithm"])]:
        runs = data[data["algorithm"] == algorithm].set_index("seed")

        def cell(seed: int, runs: pd.DataFrame = runs) -> str:
            if seed not in runs.index:
                return "-"
            return f"{runs.loc[seed, 'best_return']:.{digits}f} / {runs.loc[seed, 'final_return']:.{digits}f}"

        rows.append({"algorithm": plots.LABELS[algorithm], **{f"seed {seed}": cell(seed) for seed in seeds}})
    return markdown_table(rows, list(rows[0]))


def value_figure(frame: pd.DataFrame, out: Path, name: str = "fig7c_pendulum.png") -> str | None:
    """Fig. 7(c)'s shape: Pendulum's value estimate (solid) and its Monte-Carlo truth (dashed) against update
    periods, on the IID states and on the greedy-visited states."""
    data = frame[frame["task"] == PENDULUM]
    if data.empty or "iid_q_estimate" not in data:
        return None
    fig, axes = plt.subplots(1, len(VALUE_SETS), figsize=(10.4, 3.8), sharey=True)
    for ax, (prefix, label) in zip(axes, VALUE_SETS, strict=True):
        for algorithm in plots._algorithms(data):
            plots.band(ax, data, f"{prefix}q_estimate", algorithm)
            plots.band(ax, data, f"{prefix}q_true", algorithm, linestyle="--", label="")
        ax.set_title(f"Pendulum-v1, {label}: estimate (solid), Monte-Carlo (dashed)", fontsize=9)
        ax.set_xlabel(f"update periods ({plots.PERIOD} updates)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("value")
    axes[0].legend(fontsize=8)
    plots.save_figure(fig, out / name)
    return name


def flag_figure(frame: pd.DataFrame, out: Path, name: str = "mountaincar_flag.png") -> str | None:
    """The share of MountainCar's test episodes that reach the flag, against update periods."""
    data = frame[frame["task"] == MOUNTAINCAR]
    if data.empty or "eval_terminated" not in data or data["eval_terminated"].isna().all():
        return None
    fig, ax = plt.subplots(figsize=(5.6, 3.6))
    for algorithm in plots._algorithms(data):
        plots.seed_lines(ax, data, "eval_terminated", algorithm)  # a share: no band past 0 or 1
    ax.set_ylim(-0.05, 1.05)
    ax.set_title("MountainCarContinuous-v0: test episodes that reach the flag", fontsize=9)
    ax.set_xlabel(f"update periods ({plots.PERIOD} updates)")
    ax.set_ylabel("share of the 100 test episodes")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    plots.save_figure(fig, out / name)
    return name


def main(argv: Sequence[str] | None = None) -> int:
    results, out = verdicts.study_folders(__doc__, "control", argv)
    control, medium = PRESETS["control"], PRESETS["medium"]
    scores = control_scores(results / "control", control.updates)
    scores.to_csv(out / "control_scores.csv", index=False)
    rows = verdict_rows(scores, seeds=len(control.seeds))
    # the medium runs at the control preset's budgets: the same updates, another width
    same = {task: min(medium.updates[task], control.updates[task]) for task in (MAZE1, CARTPOLE)}
    narrow = control_scores(results / "medium", same)
    at_medium = {(r["claim"], r["task"]): r for r in verdict_rows(narrow, (MAZE1, CARTPOLE), len(medium.seeds))}
    for row in rows:
        other = at_medium.get((row["claim"], row["task"]))
        row["at [64, 64] (medium)"] = ("no runs" if narrow.empty else other["verdict"]) if other else "-"
    finished = scores.groupby("task").size().to_dict() if not scores.empty else {}
    budgets = ", ".join(f"{task} {n:,}" for task, n in control.updates.items())
    lines = [
        "# Figs. 2(a), 4, 5 and 7(c) at [400, 300]",
        "",
        f"Finished runs per task: {finished}. Updates per run: {budgets}. The medium column judges the same "
        "claim on the medium preset's runs ([64, 64]) at the same number of updates (Maze1: their first "
        f"{control.updates[MAZE1]:,}).",
        "",
        *markdown_table(rows, ["figure", "claim", "task", "verdict", "at [64, 64] (medium)", "numbers"]),
        "",
        *verdicts.calibration_note(verdicts.seed_count(scores)),
        "## MountainCar: the flag",
        "",
        *flag_table(scores),
        "",
    ]
    finished_tasks = [task for task in control.updates if finished.get(task)]
    if finished_tasks:
        lines += [
            "## Per seed: best evaluation / final return",
            "",
            "The best mean test return of a run's evaluations, and its final return (the mean of the last "
            f"{plots.LAST}).",
            "",
        ]
        for task in finished_tasks:
            lines += [f"{task}:", "", *seed_table(scores, task), ""]
    delay = PRESETS["delay"]
    delayed = control_scores(results / "delay", delay.updates)
    if not delayed.empty:
        delayed.to_csv(out / "delay_scores.csv", index=False)
        lines += [
            "## TD3 at policy delay 1 (the `delay` preset)",
            "",
            "TD3's own delay of 2 gives its actor half the updates of AD3's and UAD3's (delay 1, Algorithm 1 "
            f"as written): the claims where they beat TD3, against TD3 at delay 1 ({len(delayed)} runs, the "
            "control preset's settings).",
            "",
            *markdown_table(delay_rows(scores, delayed), ["task", "claim", "verdict", "numbers"]),
            "",
        ]
    if not narrow.empty:
        lines += [
            "## The same claims at [64, 64] (medium preset, the same updates)",
            "",
            *markdown_table(list(at_medium.values()), ["figure", "claim", "task", "verdict", "numbers"]),
            "",
        ]
    figures = []
    if plots.finished_runs(results / "control"):
        frame = plots.load_results([results / "control"])
        figures = [*plots.learning_curves(frame, out), value_figure(frame, out), flag_figure(frame, out)]
    figures = [f for f in figures if f]
    if figures:
        lines += ["Figures: " + ", ".join(f"`{f}`" for f in figures) + ".", ""]
    (out / "verdicts.md").write_text("\n".join(lines))
    print(f"wrote verdicts.md and {len(figures)} figures in {out} ({len(scores)} control runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
