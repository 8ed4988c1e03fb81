"""The decisive grid's verdicts, by the plan registered in ``results/decisive/PLAN.md`` before the grid's first run.

    python -m benchmarks.decisive_study                  # reads results/{decisive,arm,control,ablation}
    python -m benchmarks.decisive_study --out /tmp/page  # the page elsewhere

Every step is the plan's:

- **Runs.** The 330 runs of the ``decisive`` preset (6 algorithms x 11 tasks x seeds 0-4), each read from the folder
  of the preset that ran it (:meth:`benchmarks.presets.Preset.source`: 144 are borrowed from the ``arm``,
  ``control`` and ``ablation`` grids), at the preset's budget: final return (the mean of the last 3 evaluations) and
  AUC (the mean test return over all of them), normalised to the fixed references of
  ``results/aggregate/references.csv`` (0 = a random policy, 1 = the best return the env allows).
- **Hypotheses.** H1 AD3 - TD3, H2 AD3 - AD3-fixed, H3 UAD3 - UDDPG, H4 UAD3 - UTD3 (the paper's side: X above),
  H5 UTD3 - UDDPG (two-sided); secondary D1 UTD3 - TD3 and D2 UAD3 - AD3 (:data:`HYPOTHESES`).
- **Verdict of each:** the family-weighted IQM of the per-task differences d_t with the inversion of the exact
  sign-flip test over the 11 tasks (:func:`benchmarks.aggregate.compare`); equivalence (H2, H5) by TOST, the 90%
  interval inside +/- :data:`MARGIN`; Holm's step-down over the five primary final-return tests (:func:`holm`).
- **Secondary, descriptive and exploratory:** per-task Welch words on the raw returns, lambda(s)'s distribution,
  performance profiles, and (exploratory) borrowed seeds 0-2 against new seeds 3-4.

Until all 330 runs are in, the page says **interim** and decides nothing: a contrast is then computed over the tasks
where both its arms have all five seeds. No step draws random numbers: every rerun gives the same numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import aggregate, budgets, plots, verdicts
from benchmarks.presets import LAST, PRESETS, Preset
from benchmarks.run import run_path

RESULTS = Path(__file__).resolve().parent / "results"
OUT = RESULTS / "decisive"
DECISIVE = PRESETS["decisive"]
#: the equivalence margin of H2 and H5 on the normalised score (the plan's; 5% of the random-to-best span)
MARGIN = 0.05
#: the family-wise level of Holm's correction over the primary tests
FAMILY_LEVEL = 0.05
#: the plan's per-run estimate, seconds with both cores busy: the earlier grids' times scaled by the kernel route's
#: measured per-update ratio of about 0.62 (PLAN.md, "Size and commit"; UTD3 never ran a grid before, taken as 500)
PLAN_RUN_S = {
    a: 0.62 * s for a, s in {"td3": 370, "ad3": 550, "ad3-fixed": 480, "uddpg": 470, "utd3": 500, "uad3": 800}.items()
}
#: the lambda(s) quantile columns the runner writes at every evaluation (AD3 and UAD3)
LAMBDA_COLUMNS = (
    "lambda_q05",
    "lambda_q25",
    "lambda_q50",
    "lambda_q75",
    "lambda_q95",
    "lambda_below_0_1",
    "lambda_above_0_9",
)


@dataclass(frozen=True)
class Hypothesis:
    """X - Y; ``sided``: the paper's side is "X above" (True) or the test is two-sided (False)."""

    name: str
    x: str
    y: str
    sided: bool
    primary: bool = True
    #: the equivalence margin (None: no equivalence test registered)
    margin: float | None = None

    @property
    def label(self) -> str:
        return f"{plots.LABELS[self.x]} - {plots.LABELS[self.y]}"


HYPOTHESES = (
    Hypothesis("H1", "ad3", "td3", sided=True),
    Hypothesis("H2", "ad3", "ad3-fixed", sided=True, margin=MARGIN),
    Hypothesis("H3", "uad3", "uddpg", sided=True),
    Hypothesis("H4", "uad3", "utd3", sided=True),
    Hypothesis("H5", "utd3", "uddpg", sided=False, margin=MARGIN),
    Hypothesis("D1", "utd3", "td3", sided=False, primary=False),
    Hypothesis("D2", "uad3", "ad3", sided=False, primary=False),
)


# ---------------------------------------------------------------------------------------------------------------
# The runs
# ---------------------------------------------------------------------------------------------------------------


def run_file(results: Path, preset: Preset, run: tuple[str, str, int]) -> Path:
    """The results CSV of ``run`` in the folder of the preset that ran it (the lender of a borrowed run)."""
    return run_path(Path(results), preset.source(run), *run)


def read_run(path: Path, budget: int) -> dict[str, object] | None:
    """One finished run's scores at ``budget``: final return (mean of the last :data:`LAST` evaluations), AUC (mean
    of all), the run's commit and wall time, and lambda(s)'s distribution at its last evaluation where recorded.
    None when the run has no evaluation at the budget (unfinished)."""
    data = pd.read_csv(path)
    data = data[data["update"] <= budget].sort_values("update")
    if data.empty or not budgets.reaches(data, budget):
        return None
    returns = data["eval_return_mean"].to_numpy(dtype=float)
    if not np.isfinite(returns).all():
        raise ValueError(f"{path}: a test return is not finite")
    meta_path = path.with_suffix(".json")
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    last = data.iloc[-1]
    row: dict[str, object] = {
        "final_return": float(returns[-LAST:].mean()),
        "auc_return": float(returns.mean()),
        "commit": str(last.get("git_commit", meta.get("git_commit", "")))[:7],
        "wall_s": float(meta.get("wall_s", last.get("wall_s", math.nan))),
        "lambda_mean": float(last["lambda_mean"])
        if "lambda_mean" in data and pd.notna(last["lambda_mean"])
        else math.nan,
    }
    for column in LAMBDA_COLUMNS:
        row[column] = float(last[column]) if column in data and pd.notna(last[column]) else math.nan
    return row


def load_scores(results: Path = RESULTS, preset: Preset = DECISIVE) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every run of ``preset``: (the finished runs' scores, one row per planned run with its state: ``done``,
    ``unfinished`` or ``missing``, and where it comes from)."""
    rows, states = [], []
    for run in preset.grid():
        algorithm, task, seed = run
        path = run_file(results, preset, run)
        source = preset.source(run)
        scores = read_run(path, preset.updates[task]) if path.exists() else None
        state = "missing" if not path.exists() else "unfinished" if scores is None else "done"
        states.append({"algorithm": algorithm, "task": task, "seed": seed, "source": source, "state": state})
        if scores is not None:
            rows.append({"algorithm": algorithm, "task": task, "seed": seed, "source": source, **scores})
    columns = ["algorithm", "task", "seed", "source", "final_return", "auc_return", "commit", "wall_s", "lambda_mean"]
    return pd.DataFrame(rows, columns=[*columns, *LAMBDA_COLUMNS]), pd.DataFrame(states)


def complete_tasks(scores: pd.DataFrame, algorithms: Sequence[str], seeds: Sequence[int]) -> list[str]:
    """The tasks (in the preset's order) on which every one of ``algorithms`` has every one of ``seeds``."""
    done = []
    for task in DECISIVE.tasks:
        data = scores[scores["task"] == task]
        if all(set(seeds) <= set(data.loc[data["algorithm"] == a, "seed"]) for a in algorithms):
            done.append(task)
    return done


# ---------------------------------------------------------------------------------------------------------------
# The tests
# ---------------------------------------------------------------------------------------------------------------


def holm(p_values: Sequence[float], level: float = FAMILY_LEVEL) -> list[bool]:
    """Holm's step-down: sort the m p-values, reject the k-th smallest while it is at most level / (m - k + 1) (k
    from 1), and stop at the first that is not; returns, in the input's order, which hypotheses are rejected."""
    p = np.asarray(p_values, dtype=float)
    rejected = [False] * len(p)
    for rank, index in enumerate(np.argsort(p, kind="stable")):
        if not p[index] <= level / (len(p) - rank):
            break
        rejected[index] = True
    return rejected


def hypothesis_word(hypothesis: Hypothesis, interval: tuple[float, float, float]) -> str:
    """The plan's word for a 95% interval of X - Y: sided hypotheses "reproduced" (above 0), "contradicted" (below)
    or "not established"; two-sided ones "X above", "Y above" or "not established"."""
    side = verdicts.side(interval)
    if side == 0:
        return "not established"
    if hypothesis.sided:
        return "reproduced" if side > 0 else "contradicted"
    x, y = plots.LABELS[hypothesis.x], plots.LABELS[hypothesis.y]
    return f"{x} above {y}" if side > 0 else f"{y} above {x}"


def decide(scores: pd.DataFrame, hypothesis: Hypothesis, measure: str, tasks: Sequence[str]) -> dict[str, object]:
    """One hypothesis on one measure (``final`` or ``AUC``) over ``tasks``: the aggregate comparison
    (:func:`benchmarks.aggregate.compare`), the exact flip p-value of its IQM, its word, and the TOST result where a
    margin is registered."""
    column = f"{measure.lower()}_score"
    data = scores[scores["task"].isin(tasks)]
    result = aggregate.compare(data, hypothesis.x, hypothesis.y, column)
    d, weights = np.asarray(result["d"]), np.asarray(result["weights"])
    result["iqm_p"] = float(verdicts.flip_pvalues(d, weights, "iqm")) if d.size else math.nan
    result["word"] = hypothesis_word(hypothesis, result["iqm"])
    if hypothesis.margin is not None and d.size:
        equal, interval90 = verdicts.aggregate_equivalent(d, weights, hypothesis.margin, "iqm")
        result["equivalent"], result["iqm90"] = equal, interval90
    return result


def decide_all(scores: pd.DataFrame, tasks_of: dict[str, list[str]]) -> pd.DataFrame:
    """Every hypothesis on both measures, with Holm's correction over the primary final-return tests."""
    rows = []
    for hypothesis in HYPOTHESES:
        for measure in aggregate.MEASURES:
            tasks = tasks_of[hypothesis.name]
            result = decide(scores, hypothesis, measure, tasks)
            iqm, mean, p_improve = result["iqm"], result["mean"], result["p_improve"]
            rows.append(
                {
                    "hypothesis": hypothesis.name,
                    "contrast": hypothesis.label,
                    "x": hypothesis.x,
                    "y": hypothesis.y,
                    "measure": measure,
                    "primary": hypothesis.primary and measure == "final",
                    "tasks": len(result["tasks"]),
                    "iqm": iqm[0],
                    "iqm_low": iqm[1],
                    "iqm_high": iqm[2],
                    "iqm_p": result["iqm_p"],
                    "word": result["word"],
                    "mean": mean[0],
                    "mean_low": mean[1],
                    "mean_high": mean[2],
                    "p_improve": p_improve[0],
                    "p_improve_low": p_improve[1],
                    "p_improve_high": p_improve[2],
                    "tasks_x_above": int((np.asarray(result["d"]) > 0).sum()),
                    "margin": hypothesis.margin if hypothesis.margin is not None else math.nan,
                    "iqm90_low": result["iqm90"][1] if "iqm90" in result else math.nan,
                    "iqm90_high": result["iqm90"][2] if "iqm90" in result else math.nan,
                    "equivalent": result.get("equivalent", ""),
                }
            )
    table = pd.DataFrame(rows)
    primary = table["primary"]
    rejected = holm(table.loc[primary, "iqm_p"].tolist())
    table["holm_rejected"] = ""
    table.loc[primary, "holm_rejected"] = rejected
    table["holm_word"] = ""
    for index, reject in zip(table.index[primary], rejected, strict=True):
        hypothesis = next(h for h in HYPOTHESES if h.name == table.at[index, "hypothesis"])
        point = table.at[index, "iqm"]
        table.at[index, "holm_word"] = (
            hypothesis_word(hypothesis, (point, point, point)) if reject and point != 0 else "not established"
        )
    return table


def per_task_words(scores: pd.DataFrame, tasks: Sequence[str]) -> pd.DataFrame:
    """Each contrast on each task, final and AUC: Welch's 95% interval of X - Y on the raw returns and its word
    (secondary: at 5 seeds a side they decide no hypothesis)."""
    rows = []
    for hypothesis in HYPOTHESES:
        for task in tasks:
            data = scores[scores["task"] == task]
            for measure, column in aggregate.MEASURES.items():
                a, b = verdicts.values(data, hypothesis.x, column), verdicts.values(data, hypothesis.y, column)
                if a.size < 2 or b.size < 2:
                    continue
                interval = verdicts.welch(a, b)
                rows.append(
                    {
                        "hypothesis": hypothesis.name,
                        "contrast": hypothesis.label,
                        "task": task,
                        "measure": measure,
                        "seeds": f"{a.size}/{b.size}",
                        "difference": interval[0],
                        "low": interval[1],
                        "high": interval[2],
                        "word": hypothesis_word(hypothesis, interval),
                    }
                )
    return pd.DataFrame(rows)


def lambda_table(scores: pd.DataFrame) -> list[dict[str, str]]:
    """Per task and algorithm (AD3, UAD3), lambda(s) over the value states at the last evaluation: the median over
    the runs that recorded its distribution of each quantile and share, and the mean of lambda_mean over all runs."""
    rows = []
    for algorithm in ("ad3", "uad3"):
        for task in DECISIVE.tasks:
            data = scores[(scores["algorithm"] == algorithm) & (scores["task"] == task)]
            recorded = data.dropna(subset=["lambda_q50"])
            if data.empty:
                continue
            row = {
                "algorithm": plots.LABELS[algorithm],
                "task": task,
                "mean lambda (runs)": f"{data['lambda_mean'].mean():.3f} ({data['lambda_mean'].notna().sum()})",
                "runs with quantiles": str(len(recorded)),
            }
            for column in LAMBDA_COLUMNS:
                label = column.replace("lambda_", "").replace("below_0_1", "< 0.1").replace("above_0_9", "> 0.9")
                row[label] = f"{recorded[column].median():.3f}" if len(recorded) else "-"
            rows.append(row)
    return rows


def lambda_figure(results: Path, scores: pd.DataFrame, out: Path, name: str = "lambda_quantiles.png") -> str | None:
    """lambda(s)'s 5/25/50/75/95% quantiles over the value states against updates, per task, for AD3 and UAD3 (the
    median over the runs that recorded them). Descriptive."""
    recorded = scores.dropna(subset=["lambda_q50"])
    if recorded.empty:
        return None
    tasks = [t for t in DECISIVE.tasks if t in set(recorded["task"])]
    columns = 4
    rows = math.ceil(len(tasks) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.4 * columns, 2.6 * rows), squeeze=False, sharey=True)
    for ax, task in zip(axes.ravel(), tasks, strict=False):
        for algorithm in ("ad3", "uad3"):
            runs = recorded[(recorded["task"] == task) & (recorded["algorithm"] == algorithm)]
            if runs.empty:
                continue
            frames = [
                pd.read_csv(run_file(results, DECISIVE, (algorithm, task, int(seed))))[["update", *LAMBDA_COLUMNS[:5]]]
                for seed in runs["seed"]
            ]
            curve = pd.concat(frames).groupby("update").median()
            color = plots.COLORS[algorithm]
            ax.fill_between(curve.index, curve["lambda_q05"], curve["lambda_q95"], color=color, alpha=0.12, lw=0)
            ax.fill_between(curve.index, curve["lambda_q25"], curve["lambda_q75"], color=color, alpha=0.3, lw=0)
            ax.plot(
                curve.index, curve["lambda_q50"], color=color, lw=1.4, label=f"{plots.LABELS[algorithm]} ({len(runs)})"
            )
        ax.axhline(0.5, color="k", lw=0.5, ls=":")
        ax.set_title(task.split("/")[-1], fontsize=9)
        ax.set_xlabel("updates (thousands)", fontsize=8)
        ax.xaxis.set_major_formatter(lambda value, _: f"{value / 1000:g}")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes.ravel()[len(tasks) :]:
        ax.axis("off")
    fig.suptitle(
        "lambda(s) over the value states: median (line), 25-75% and 5-95% (bands), median over runs", fontsize=10
    )
    plots.save_figure(fig, out / name)
    return name


def borrowed_check(scores: pd.DataFrame) -> list[dict[str, str]]:
    """Exploratory: per algorithm, on each task where some of its five seeds are borrowed and the others are this
    grid's own (all five finished), d = (mean normalised final score of the borrowed seeds) - (that of the new
    ones); the family-weighted mean of d over those tasks, and on how many it is positive."""
    rows = []
    for algorithm in DECISIVE.algorithms:
        d, tasks, kinds = [], [], set()
        for task in DECISIVE.tasks:
            data = scores[(scores["algorithm"] == algorithm) & (scores["task"] == task)]
            lent = [DECISIVE.source((algorithm, task, int(seed))) != "decisive" for seed in data["seed"]]
            borrowed, new = data[np.array(lent, dtype=bool)], data[~np.array(lent, dtype=bool)]
            if len(data) == len(DECISIVE.seeds) and len(borrowed) and len(new):
                d.append(float(borrowed["final_score"].mean() - new["final_score"].mean()))
                tasks.append(task)
                kinds.add(f"seeds {borrowed['seed'].min()}-{borrowed['seed'].max()} borrowed")
        if not d:
            continue
        weights = verdicts.family_weights(tasks)
        rows.append(
            {
                "algorithm": plots.LABELS[algorithm],
                "tasks": f"{len(d)} ({'; '.join(sorted(kinds))})",
                "borrowed - new (family-weighted mean)": f"{float(np.dot(d, weights / weights.sum())):+.3f}",
                "tasks where the borrowed seeds are higher": f"{sum(v > 0 for v in d)} of {len(d)}",
                "largest absolute difference": f"{max(map(abs, d)):.3f}",
            }
        )
    return rows


#: the simulated effects (d_t's mean in units of its SD across tasks) and draws of :func:`resolution`
RESOLUTION_EFFECTS = (0.5, 1.0, 2.0, 5.0)
RESOLUTION_DRAWS = 400


def resolution(
    tasks: Sequence[str], effects: Sequence[float] = RESOLUTION_EFFECTS, draws: int = RESOLUTION_DRAWS
) -> pd.DataFrame:
    """How small the registered test's p-value can get at these tasks' family weights. Per effect, ``draws`` sets
    of per-task differences d_t ~ N(effect, 1) (seeded: :data:`benchmarks.verdicts.SEED`); the share whose exact
    flip p-value is at most 0.05 (the unadjusted word) and at most 0.01 (Holm's first step over 5 tests), for the
    weighted IQM (the verdict's statistic) and the weighted mean, and the share of draws with every d_t positive.
    The IQM trims a quarter of the weight mass at each end, so a sign pattern that flips only trimmed tasks can be
    as extreme as the observed one: its p-value has a floor that the mean's has not."""
    weights = verdicts.family_weights(tasks)
    rng = np.random.default_rng(verdicts.SEED)
    rows = []
    for effect in effects:
        d = rng.normal(effect, 1.0, (draws, len(tasks)))
        iqm, mean = verdicts.flip_pvalues(d, weights, "iqm"), verdicts.flip_pvalues(d, weights, "mean")
        rows.append(
            {
                "effect (SDs)": effect,
                "all d_t > 0": float((d > 0).all(axis=1).mean()),
                "IQM p <= 0.05": float((iqm <= 0.05).mean()),
                "IQM p <= 0.01": float((iqm <= 0.01).mean()),
                "mean p <= 0.05": float((mean <= 0.05).mean()),
                "mean p <= 0.01": float((mean <= 0.01).mean()),
            }
        )
    return pd.DataFrame(rows)


def _row(table: pd.DataFrame, name: str, measure: str = "final") -> pd.Series:
    return table[(table["hypothesis"] == name) & (table["measure"] == measure)].iloc[0]


def user_sentences(table: pd.DataFrame, wall: dict[str, float] | None = None) -> tuple[str, str]:
    """The two sentences a user can act on, read off the plan's "What each outcome would mean" from the Holm words
    of the primary (final-return) tests and the equivalence tests: what the adaptive weight buys over lambda = 0.5
    (H1, H2), and whether UAD3's lead is the combined critic's or the data regime's (H3, H4, H5; D1, D2).
    ``wall``: the mean seconds per run by algorithm, for the fixed weight's cost."""
    setting = "At [400, 300] and 2.5% of Table 1's Train_num (CartPole 30%), over the paper's 11 tasks at 5 seeds"
    h1, h2 = _row(table, "H1"), _row(table, "H2")
    h3, h4, h5 = _row(table, "H3"), _row(table, "H4"), _row(table, "H5")
    d1, d2 = _row(table, "D1"), _row(table, "D2")

    def iqm(r: pd.Series) -> str:
        return f"IQM of the per-task difference {_interval(r.iqm, r.iqm_low, r.iqm_high)}"

    if h2.holm_word == "reproduced":
        weight = f"{setting}, AD3's adaptive weight returns more than a fixed lambda = 0.5 ({iqm(h2)})."
    elif h2.holm_word == "contradicted":
        weight = f"{setting}, a fixed lambda = 0.5 returns more than AD3's adaptive weight ({iqm(h2)})."
    elif isinstance(h2.equivalent, bool | np.bool_) and h2.equivalent:
        cost = ""
        if wall and "ad3" in wall and "ad3-fixed" in wall:
            cost = f" (a run took {wall['ad3-fixed']:.0f} s against AD3's {wall['ad3']:.0f} s here)"
        weight = (
            f"{setting}, the adaptive weight buys no return that a fixed lambda = 0.5 does not: AD3 and AD3-fixed "
            f"are equivalent within +/-{MARGIN} of the normalised score (90% interval "
            f"[{h2.iqm90_low:+.3f}, {h2.iqm90_high:+.3f}]), and the fixed weight costs less per update{cost}."
        )
        if h1.holm_word == "reproduced":
            weight += (
                " AD3 beats TD3 here, so what beats TD3 is AD3 with any weight of the two critics, not the weight's "
                "adaptation; no run of this grid isolates which part of the rest does it."
            )
    else:
        weight = (
            f"{setting}, whether the adaptive weight buys return over a fixed lambda = 0.5 is not established after "
            f"Holm's correction (unadjusted: {h2.word}; the IQM of the normalised score's per-task difference "
            f"{_interval(h2.iqm, h2.iqm_low, h2.iqm_high)}), and equivalence within "
            f"+/-{MARGIN} is not shown (90% interval [{h2.iqm90_low:+.3f}, {h2.iqm90_high:+.3f}])."
        )
    regimes = (
        f"the same update under the two data regimes: UTD3 - TD3 {d1.word} ({iqm(d1)}), "
        f"UAD3 - AD3 {d2.word} ({iqm(d2)})"
    )
    h5_same = h5.holm_word == "not established" or (isinstance(h5.equivalent, bool | np.bool_) and h5.equivalent)
    if h4.holm_word == "contradicted":
        lead = f"{setting}, UTD3 beats UAD3 on the same data ({iqm(h4)}): the adaptive combined critic is not what "
        lead += "makes UAD3 strong."
    elif h3.holm_word == "reproduced" and h4.holm_word == "reproduced":
        lead = (
            f"{setting}, UAD3's lead over UDDPG ({iqm(h3)}) holds against TD3's twin critics on the same virtual "
            f"agents' data ({iqm(h4)}): it is the combined critic's, not the data regime's alone."
        )
    elif h3.holm_word == "reproduced" and h5.holm_word == "UTD3 above UDDPG":
        lead = (
            f"{setting}, UAD3's lead over UDDPG ({iqm(h3)}) is the twin critics': UTD3 leads UDDPG too ({iqm(h5)}) "
            f"and UAD3 is not shown above UTD3 ({iqm(h4)})."
        )
    elif h3.holm_word == "not established" and h4.holm_word == "not established" and h5_same:
        lead = (
            f"{setting}, on the virtual agents' data UAD3, UTD3 and UDDPG are not told apart (UAD3 - UDDPG: "
            f"{iqm(h3)}; UAD3 - UTD3: {iqm(h4)}; UTD3 - UDDPG: {iqm(h5)}), so UAD3's lead over the replay-buffer "
            f"algorithms is the data regime's; {regimes}."
        )
    else:
        lead = (
            f"{setting}, the plan names no reading for this outcome: UAD3 - UDDPG {h3.holm_word} ({iqm(h3)}), "
            f"UAD3 - UTD3 {h4.holm_word} ({iqm(h4)}), UTD3 - UDDPG {h5.holm_word} ({iqm(h5)}); {regimes}."
        )
    return weight, lead


def three_to_five(scores: pd.DataFrame, table: pd.DataFrame, tasks_of: dict[str, list[str]]) -> list[str]:
    """The page's section on what changed from 3 seeds to 5: every hypothesis recomputed from seeds 0-2 alone on the
    same tasks, beside its 5-seed word (not a registered test: it says what the two added seeds decided)."""
    three = decide_all(scores[scores["seed"] <= 2], tasks_of)
    rows = []
    for r3, r5 in zip(three.itertuples(), table.itertuples(), strict=True):
        if not r5.tasks:
            continue
        rows.append(
            {
                "": r5.hypothesis,
                "X - Y": r5.contrast,
                "measure": r5.measure,
                "3 seeds: IQM [95%]": _interval(r3.iqm, r3.iqm_low, r3.iqm_high),
                "3 seeds: word": r3.word,
                "5 seeds: IQM [95%]": _interval(r5.iqm, r5.iqm_low, r5.iqm_high),
                "5 seeds: word": r5.word,
            }
        )
    if not rows:
        return []
    return [
        "## From 3 seeds to 5",
        "",
        "Each hypothesis recomputed from seeds 0-2 alone, on the same tasks, beside its 5-seed result (not a "
        "registered test: it shows what the two added seeds changed).",
        "",
        *verdicts.markdown_table(rows, list(rows[0])),
        "",
    ]


# ---------------------------------------------------------------------------------------------------------------
# Exploratory: what the analysis' own choices do to the primary verdicts
# ---------------------------------------------------------------------------------------------------------------

#: CartPole's upper reference is our choice (its reward has no finite bound); the sensitivity doubles it
CARTPOLE = "AD3/CartPoleContinuous-v0"


def _primary_cells(scores: pd.DataFrame, tasks: Sequence[str], uniform: bool = False) -> dict[str, str]:
    """The five primary (final) tests over ``tasks``: per hypothesis its IQM, 95% flip interval, exact p and word,
    and which Holm rejects; ``uniform`` weighs every task the same instead of every family."""
    cells: dict[str, str] = {}
    p_values = []
    primary = [h for h in HYPOTHESES if h.primary]
    for hypothesis in primary:
        result = decide(scores, hypothesis, "final", tasks)
        interval, p = result["iqm"], float(result["iqm_p"])
        if uniform:
            d = np.asarray(result["d"])
            weights = np.full(d.size, 1.0 / d.size)
            interval, p = verdicts.flip_interval(d, weights, "iqm"), float(verdicts.flip_pvalues(d, weights, "iqm"))
        p_values.append(p)
        word = hypothesis_word(hypothesis, interval)
        cells[hypothesis.name] = f"{_interval(interval[0], interval[1], interval[2])}, p {p:.3f}, {word}"
    rejected = [h.name for h, r in zip(primary, holm(p_values), strict=True) if r]
    cells["Holm rejects"] = ", ".join(rejected) if rejected else "none"
    return cells


def sensitivity(raw: pd.DataFrame, references: pd.DataFrame, tasks: Sequence[str]) -> list[dict[str, str]]:
    """**Exploratory** (named after the data; no verdict changes): the five primary tests re-run under the
    analysis' own choices changed one at a time: each task weighing the same (not each family), CartPole's upper
    reference doubled (1,000 is our choice), and each env family left out in turn."""
    scores = aggregate.normalise(raw, references)
    rows = [{"variant": "registered (family weights, the plan's references)", **_primary_cells(scores, tasks)}]
    rows.append({"variant": "each task weighs 1/11", **_primary_cells(scores, tasks, uniform=True)})
    if CARTPOLE in set(references["task"]):
        doubled = references.copy()
        doubled.loc[doubled["task"] == CARTPOLE, "upper_return"] *= 2
        rows.append(
            {
                "variant": "CartPole's upper reference 2,000 (not 1,000)",
                **_primary_cells(aggregate.normalise(raw, doubled), tasks),
            }
        )
    for family in dict.fromkeys(verdicts.family(t) for t in tasks):
        rest = [t for t in tasks if verdicts.family(t) != family]
        rows.append({"variant": f"without {family}", **_primary_cells(scores, rest)})
    return rows


def smallest_margin(table: pd.DataFrame) -> dict[str, float]:
    """**Exploratory**: per hypothesis with a registered margin, on the final return, the smallest margin at which
    its 90% interval would lie inside it (the plan's margin is fixed; this only says how far it was)."""
    final = table[(table["measure"] == "final") & table["margin"].notna()]
    return {r.hypothesis: float(max(abs(r.iqm90_low), abs(r.iqm90_high))) for r in final.itertuples()}


# ---------------------------------------------------------------------------------------------------------------
# The page
# ---------------------------------------------------------------------------------------------------------------


def _interval(point: float, low: float, high: float, digits: int = 3) -> str:
    return f"{point:+.{digits}f} [{low:+.{digits}f}, {high:+.{digits}f}]"


def _allows(low: float, high: float) -> str:
    return verdicts.allows((0.0, low, high), digits=3)


def make_page(results: Path = RESULTS, out: Path = OUT, references: Path = aggregate.REFERENCES) -> pd.DataFrame:
    """Write ``verdicts.md``, ``verdicts.csv``, ``per_task.csv``, ``scores.csv`` and the figures into ``out``;
    return the verdicts table."""
    out.mkdir(parents=True, exist_ok=True)
    raw, states = load_scores(results)
    scores = aggregate.normalise(raw, pd.read_csv(references)) if len(raw) else raw
    scores.to_csv(out / "scores.csv", index=False)
    counts = states["state"].value_counts()
    done, planned = int(counts.get("done", 0)), len(states)
    interim = done < planned
    seeds = tuple(DECISIVE.seeds)
    tasks_of = {h.name: complete_tasks(scores, (h.x, h.y), seeds) for h in HYPOTHESES}
    table = decide_all(scores, tasks_of)
    table.to_csv(out / "verdicts.csv", index=False)
    all_tasks = complete_tasks(scores, DECISIVE.algorithms, seeds)  # every algorithm with all five seeds
    words = per_task_words(scores, DECISIVE.tasks)
    words.to_csv(out / "per_task.csv", index=False)
    new = states[states["source"] == "decisive"]
    new_done = scores[scores["source"] == "decisive"]
    per_run = new_done.groupby("algorithm")["wall_s"].mean().to_dict() if len(new_done) else {}
    label = "**Interim: the grid is not complete, and this page decides nothing.** " if interim else ""
    lines = [
        "# The decisive grid: the paper's own contrasts at 5 seeds",
        "",
        f"{label}Runs in: {done} of {planned} ({int((new['state'] == 'done').sum())} of {len(new)} new, "
        f"{done - int((new['state'] == 'done').sum())} of {planned - len(new)} borrowed). The plan, registered "
        "before the first run: [`PLAN.md`](PLAN.md). Made by `python -m benchmarks.decisive_study`.",
        "",
        "**Setting.** Width [400, 300] (the YAMLs' networks); 20,000 updates (2.5% of Table 1's Train_num) on every "
        "task but CartPole, 30,000 (30%); learning from 1,000 transitions; 5 seeds (0-4) per algorithm and task; "
        "11 tasks in six env families, each family weighing 1/6. Scores are normalised: 0 = a uniformly random "
        "policy, 1 = the best return the env allows (`results/aggregate/references.csv`).",
        "",
        "## Answer",
        "",
        *(
            [
                "The two sentences a user can act on (what the adaptive weight buys over lambda = 0.5; whether "
                "UAD3's lead is the combined critic's or the data regime's) are read off the plan's outcomes "
                "(`user_sentences`) once all 330 runs are in; until then this page gives none.",
                "",
            ]
            if interim
            else [f"- **{sentence}**" for sentence in user_sentences(table, per_run)] + [""]
        ),
        "## The hypotheses",
        "",
        "Per task t, d_t = the mean normalised score of X's 5 runs - that of Y's. The verdict statistic is the "
        "family-weighted IQM of d_t; its 95% interval inverts the exact sign-flip test over the tasks (all "
        "2^T sign patterns). Words: for H1-H4 reproduced (the interval above 0, the paper's side), contradicted "
        "(below) or not established; H5, D1 and D2 are two-sided. Holm: the five primary tests (final return) "
        f"at a family-wise {FAMILY_LEVEL:.0%}, from the IQM's exact flip p-values. Equivalence (H2, H5): the 90% "
        f"interval inside +/-{MARGIN} (set in the plan before the data).",
        "",
    ]
    rows = []
    for r in table.itertuples():
        rows.append(
            {
                "": r.hypothesis,
                "X - Y": r.contrast,
                "measure": r.measure,
                "tasks": str(r.tasks),
                "IQM of d_t [95%]": _interval(r.iqm, r.iqm_low, r.iqm_high) if r.tasks else "-",
                "flip p": f"{r.iqm_p:.3f}" if r.tasks else "-",
                "word": r.word + (" (interim)" if interim and r.tasks else ""),
                "Holm word": r.holm_word if r.primary else "(secondary)",
                "equivalence at +/-0.05 (90%)": (
                    "-"
                    if math.isnan(r.margin)
                    else f"{'does as well' if r.equivalent else 'not shown'} [{r.iqm90_low:+.3f}, {r.iqm90_high:+.3f}]"
                ),
                "mean of d_t [95%]": _interval(r.mean, r.mean_low, r.mean_high) if r.tasks else "-",
                "P(X > Y) [95%]": f"{r.p_improve:.2f} [{r.p_improve_low:.2f}, {r.p_improve_high:.2f}]"
                if r.tasks
                else "-",
                "tasks X > Y": f"{r.tasks_x_above} of {r.tasks}",
            }
        )
    lines += [*verdicts.markdown_table(rows, list(rows[0])), ""]
    for r in table[table["word"] == "not established"].itertuples():
        if r.tasks and math.isfinite(r.iqm_low) and math.isfinite(r.iqm_high):
            lines.append(
                f"- {r.hypothesis} {r.contrast} ({r.measure}): the interval allows {_allows(r.iqm_low, r.iqm_high)}."
            )
    lines += [
        "",
        "Tasks per contrast: "
        + "; ".join(f"{h.name} {len(tasks_of[h.name])}" for h in HYPOTHESES)
        + (" (interim: the tasks where both arms have all five seeds)." if interim else "."),
        "",
    ]
    profile = (
        aggregate.profile_figure(scores[scores["task"].isin(all_tasks)], list(DECISIVE.algorithms), out)
        if all_tasks
        else None
    )
    levels = {
        m: aggregate.descriptive_levels(
            scores[scores["task"].isin(all_tasks)], DECISIVE.algorithms, f"{m.lower()}_score"
        )
        for m in aggregate.MEASURES
    }
    lines += three_to_five(scores, table, tasks_of)
    behaviour = resolution(DECISIVE.tasks)
    lines += [
        "## How the registered test behaves at these weights",
        "",
        f"A property of the procedure, not of the data: per-task differences d_t drawn N(effect, 1) on the 11 tasks "
        f"with their family weights, {RESOLUTION_DRAWS} draws per effect (seed {verdicts.SEED}; "
        "`decisive_study.resolution`), and the share of draws whose exact flip p-value is at most 0.05 (the "
        "unadjusted word) and at most 0.01 (Holm's first step over the five primary tests; later steps allow "
        "0.0125, 0.0167, 0.025 and 0.05).",
        "",
        *verdicts.markdown_table(
            [
                {key: (f"{value:.1f}" if key == "effect (SDs)" else f"{value:.1%}") for key, value in row.items()}
                for row in behaviour.to_dict("records")
            ],
            list(behaviour.columns),
        ),
        "",
        "The weighted IQM trims a quarter of the weight mass at each end. With five tasks of weight 1/6 and six of "
        "1/36, a sign pattern that flips only trimmed tasks can be as extreme as the observed one, so the IQM's "
        "p-value has a floor: even when every d_t has the same sign, it is at most 0.01 in only the share the "
        'table gives at the largest effect. A Holm word can therefore stay "not established" for an effect that '
        "every task shows; the unadjusted word, the mean of d_t with its interval and the count of tasks where "
        "X > Y are beside it in the table above. The weighted mean has no such floor.",
        "",
    ]
    lines += [
        "## Levels and profiles (descriptive)",
        "",
        "Per algorithm, the family-weighted IQM of its normalised scores over its runs, on the "
        f"{len(all_tasks)} tasks where all six algorithms have all five seeds.",
        "",
        *verdicts.markdown_table(
            [
                {
                    "algorithm": plots.LABELS[a],
                    **{f"IQM of normalised {m}": f"{levels[m][a]:.3f}" for m in aggregate.MEASURES},
                }
                for a in DECISIVE.algorithms
                if a in levels["final"]
            ],
            ["algorithm", *(f"IQM of normalised {m}" for m in aggregate.MEASURES)],
        ),
        "",
    ]
    if profile:
        lines += [f"Figure: [`{profile}`]({profile}), family-weighted performance profiles.", ""]
    lines += [
        "## Per task (secondary)",
        "",
        "Welch's 95% interval of X - Y on the raw returns per task (final; `per_task.csv` has AUC too), with the "
        "seeds a side in brackets. At 5 seeds a side its power at a one-SD effect is about 27%: these words decide "
        "no hypothesis.",
        "",
    ]
    final = words[words["measure"] == "final"] if len(words) else words
    task_rows = []
    for task in DECISIVE.tasks:
        row = {"task": task}
        for hypothesis in HYPOTHESES:
            cell = final[(final["task"] == task) & (final["hypothesis"] == hypothesis.name)] if len(final) else final
            row[f"{hypothesis.name} {hypothesis.label}"] = (
                "-"
                if cell.empty
                else f"{cell.iloc[0]['difference']:+.1f} [{cell.iloc[0]['low']:+.1f}, {cell.iloc[0]['high']:+.1f}] "
                f"{cell.iloc[0]['word']} ({cell.iloc[0]['seeds']})"
            )
        task_rows.append(row)
    lines += [*verdicts.markdown_table(task_rows, list(task_rows[0])), ""]
    figure = lambda_figure(results, scores, out)
    lines += [
        "## lambda(s) (descriptive)",
        "",
        "AD3's and UAD3's adaptive weight over the 2,000 value states at each run's last evaluation: the median over "
        "runs of each quantile, and the shares below 0.1 and above 0.9. Only the runs made at this grid's commit "
        "record the quantiles (seeds 3-4, except AD3's on Acrobot and RobotArm5-v1, borrowed from the ablation grid); "
        "the borrowed runs record only the mean, which the table averages over every run. A "
        "mean near 0.5 says little when the two critics are exchangeable; the spread says whether lambda(s) adapts.",
        "",
    ]
    lambdas = lambda_table(scores)
    if lambdas:
        lines += [*verdicts.markdown_table(lambdas, list(lambdas[0])), ""]
    if figure:
        lines += [f"Figure: [`{figure}`]({figure}).", ""]
    check = borrowed_check(scores)
    lines += [
        "## Borrowed seeds against new ones (exploratory)",
        "",
        "Named in the plan as exploratory; no test. The borrowed runs are TD3's, AD3's, UDDPG's and UAD3's seeds "
        "0-2 (the arm and control grids) and TD3's, AD3's and AD3-fixed's seeds 3-4 on Acrobot and RobotArm5-v1 "
        "(the ablation grid). Per algorithm, on each task where its five finished seeds mix borrowed and new runs "
        "(so not TD3's and AD3's on those two tasks, all borrowed): the mean normalised final score of the borrowed "
        "seeds - that of the new ones, family-weighted over the tasks.",
        "",
    ]
    if check:
        lines += [*verdicts.markdown_table(check, list(check[0])), ""]
    else:
        lines += ["No algorithm has all five seeds on a task yet.", ""]
    if not interim:
        rows_s = sensitivity(raw, pd.read_csv(references), all_tasks)
        margins = smallest_margin(table)
        lines += [
            "## The analysis' own choices (exploratory)",
            "",
            "Computed after the data, not in the plan; no verdict above changes. The five primary tests (final return) "
            "re-run with one of the analysis' choices changed at a time: each task weighing the same instead of each "
            "family; CartPole's upper reference doubled (1,000 is our choice: its reward has no finite bound); each "
            "env family left out in turn. Cells: the IQM of d_t [95%], its exact flip p and its unadjusted word; the "
            "last column, which of the five Holm's correction rejects. Without RobotArm five tasks remain, whose 32 "
            "sign patterns cannot give a 95% interval (unbounded ends) or a p-value below 1/16.",
            "",
            *verdicts.markdown_table(rows_s, list(rows_s[0])),
            "",
            "The smallest equivalence margin at which the final return's 90% interval would lie inside it (the plan's "
            f"is +/-{MARGIN}): " + "; ".join(f"{name} +/-{m:.3f}" for name, m in margins.items()) + ".",
            "",
        ]
    commits = scores.groupby(["source", "commit"]).size().reset_index(name="runs") if len(scores) else pd.DataFrame()
    wall = new_done["wall_s"]
    lines += [
        "## Provenance",
        "",
        "Runs by the preset that ran them and its commit:",
        "",
        *verdicts.markdown_table(
            [{"preset": r.source, "commit": f"`{r.commit}`", "runs": str(r.runs)} for r in commits.itertuples()],
            ["preset", "commit", "runs"],
        ),
        "",
        f"The new runs' wall time: {wall.sum():,.0f} s summed over {len(wall)} runs"
        + (
            "; per algorithm (mean s per run): "
            + ", ".join(
                f"{plots.LABELS[a]} {wall[new_done['algorithm'] == a].mean():.0f}"
                for a in DECISIVE.algorithms
                if (new_done["algorithm"] == a).any()
            )
            if len(wall)
            else ""
        )
        + ". Two runs at a time on 2 cores. The plan's estimate for the same runs: "
        + f"{sum(PLAN_RUN_S[a] for a in new_done['algorithm']):,.0f} s"
        + (
            f" (measured / estimate {wall.sum() / sum(PLAN_RUN_S[a] for a in new_done['algorithm']):.2f})."
            if len(wall)
            else "."
        ),
        "",
    ]
    (out / "verdicts.md").write_text("\n".join(lines))
    return table


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", default=str(RESULTS), help="folder holding the presets' results folders")
    parser.add_argument("--out", default=str(OUT), help="output folder (default results/decisive)")
    parser.add_argument("--references", default=str(aggregate.REFERENCES), help="the references CSV")
    args = parser.parse_args(argv)
    table = make_page(Path(args.results), Path(args.out), Path(args.references))
    print(
        table[["hypothesis", "measure", "tasks", "iqm", "iqm_low", "iqm_high", "iqm_p", "word", "holm_word"]].to_string(
            index=False
        )
    )
    print(f"wrote verdicts.md, verdicts.csv, per_task.csv, scores.csv and figures in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
