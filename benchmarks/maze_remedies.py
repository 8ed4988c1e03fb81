"""The maze's jam, measured: what each remedy does, and where the final agents' critics go wrong.

    python -m benchmarks.maze_remedies --jobs 2                       # the whole table (Maze1, 3 seeds)
    python -m benchmarks.maze_remedies --configs uad3-floor0.1 --seeds 0 --updates 2000   # one cell, short
    python -m benchmarks.maze_remedies --summary                      # table and figures from the results

Each configuration is one algorithm's shipped Maze1 entry (``hyperparams/<algo>.yml``) with the changes its
name says: the floor of the decayed exploration std (``noise_min_std``: 0 is Table 1's schedule, no floor),
the network width, and the obstacle reading (``obstacles="pass"``: barriers can be crossed at the jam
penalty). All run the same number of updates (iterations for UAD3/UDDPG). Every ``--eval-every`` updates:
``--episodes`` deterministic test episodes of Runout (100) steps. At the end, over a grid of maze positions:
the critic's value at the policy's action Q(s, mu(s)) (the estimate the actor ascends), the discounted
Monte-Carlo return of the final policy from s, the optimum V*(s) (``sb3_ad3.envs.maze_optimum``) and the
policy's move. The grid is 25 x 25 points; the points on cell boundaries (x or y a multiple of 0.1) and in the
barrier and the goal are left out (444 of 625 on Maze1).

Results: ``benchmarks/results/maze_remedies/<config>__seed<k>.csv`` (evaluations),
``..._maps.csv`` (the grid), ``summary.md`` and the figures ``jam_maps.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.presets import Preset, run_settings
from sb3_ad3.common.utils import write_csv_atomically

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "benchmarks" / "results" / "maze_remedies"
TASK = "AD3/Maze1-v1"

#: config -> (algorithm label, noise_min_std in action units, net_arch, obstacles)
CONFIGS: dict[str, tuple[str, float, tuple[int, ...], str]] = {
    "uad3-floor0": ("uad3", 0.0, (64, 64), "block"),
    "uad3-floor0.1": ("uad3", 0.1, (64, 64), "block"),
    "uddpg-floor0": ("uddpg", 0.0, (64, 64), "block"),
    "uddpg-floor0.1": ("uddpg", 0.1, (64, 64), "block"),
    "ad3-floor0": ("ad3", 0.0, (64, 64), "block"),
    "ad3-floor0.1": ("ad3", 0.1, (64, 64), "block"),
    "uad3-floor0.3": ("uad3", 0.3, (64, 64), "block"),
    "uddpg-floor0.3": ("uddpg", 0.3, (64, 64), "block"),
    "ad3-floor0.3": ("ad3", 0.3, (64, 64), "block"),
    "uad3-floor0.1-pass": ("uad3", 0.1, (64, 64), "pass"),
    "uad3-floor0-pass": ("uad3", 0.0, (64, 64), "pass"),
    "uad3-floor0.1-400x300": ("uad3", 0.1, (400, 300), "block"),
    "uad3-floor0.3-400x300": ("uad3", 0.3, (400, 300), "block"),  # the shipped Maze1 entry as it is
}


def settings_of(config: str, updates: int) -> dict[str, Any]:
    algorithm, floor, net_arch, obstacles = CONFIGS[config]
    preset = Preset(
        name="maze-remedies",
        algorithms=(algorithm,),
        tasks=(TASK,),
        seeds=(0,),
        updates={TASK: updates},
        learning_starts=1_000,
        net_arch=net_arch,
    )
    hp = run_settings(preset, algorithm, TASK)
    hp["noise_min_std"] = floor
    hp["env_kwargs"] = {**(hp.get("env_kwargs") or {}), "obstacles": obstacles}
    return hp


def grid_positions(resolution: int = 25):
    import numpy as np

    centres = (np.arange(resolution) + 0.5) / resolution
    xs, ys = np.meshgrid(centres, centres)
    return np.stack([xs.ravel(), ys.ravel()], axis=1)


def run_one(config: str, seed: int, updates: int, eval_every: int, episodes: int, out: str) -> dict[str, Any]:
    import numpy as np
    import torch as th

    from benchmarks.run import build_model
    from sb3_ad3.common.callbacks import (
        EveryUpdates,
        _env_actions,
        _policy_actions,
        evaluate_parallel,
        make_parallel_eval_env,
        monte_carlo_returns,
        q_estimates,
    )
    from sb3_ad3.envs import get_batched_model, make_eval_env, maze_optimum

    th.set_num_threads(1)
    algorithm, floor, net_arch, obstacles = CONFIGS[config]
    hp = settings_of(config, updates)
    started = time.time()
    model, callbacks = build_model(algorithm, TASK, hp, seed)
    eval_env = make_parallel_eval_env(lambda: make_eval_env(TASK, obstacles=obstacles), episodes)
    rows: list[dict[str, Any]] = []

    class Evaluate(EveryUpdates):
        def _evaluate(self, n_updates: int) -> None:
            result = evaluate_parallel(self.model, eval_env, seed=10_000 + seed)
            reached = float(np.mean(result["lengths"] < 100))
            rows.append(
                {
                    "config": config,
                    "seed": seed,
                    "update": n_updates,
                    "eval_return_mean": result["return_mean"],
                    "eval_return_std": result["return_std"],
                    "reached_goal_frac": reached,
                    "wall_s": round(time.time() - started, 1),
                }
            )

    from stable_baselines3.common.callbacks import CallbackList

    model.learn(int(hp["n_timesteps"]), callback=CallbackList([*callbacks, Evaluate(eval_every)]))
    path = Path(out) / f"{config}__seed{seed}.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    _write(path, rows)

    # the final agent over the maze
    batched = get_batched_model(model.env)
    optimum = maze_optimum(batched, gamma=model.gamma)
    positions = grid_positions()
    positions = positions[batched.free_mask(positions)]
    obs = positions.astype(np.float32)
    q = q_estimates(model, obs)
    mc = monte_carlo_returns(model, batched, positions, np.random.default_rng(seed))
    moves = _env_actions(model, _policy_actions(model, obs))
    maps = [
        {"x": x, "y": y, "q": qe, "mc_return": g, "v_star": v, "ax": ax, "ay": ay}
        for (x, y), qe, g, v, (ax, ay) in zip(
            positions, q["estimate"], mc, optimum.value(positions), moves, strict=True
        )
    ]
    _write(path.with_name(f"{config}__seed{seed}__maps.csv"), maps)
    with open(path.with_suffix(".json"), "w") as file:
        json.dump(
            {
                "config": config,
                "seed": seed,
                "algorithm": algorithm,
                "noise_min_std": floor,
                "net_arch": list(net_arch),
                "obstacles": obstacles,
                "updates": int(model._n_updates),
                "eval_every": eval_every,
                "episodes": episodes,
                "wall_s": round(time.time() - started, 1),
                "optimum_eval_return": optimum.eval_return,
                "settings": {k: repr(v) for k, v in hp.items()},
            },
            file,
            indent=1,
        )
    return {"config": config, "seed": seed, "final": rows[-1]["eval_return_mean"], "wall_s": time.time() - started}


def _write(path: Path, rows: list[dict[str, Any]]) -> None:
    write_csv_atomically(path, rows, list(rows[0]))


def summary(out: Path = OUT, at: Sequence[int] = (10_000, 20_000)) -> str:
    """A markdown table: per config, the mean eval return (over seeds) at the given updates, and seeds reaching."""
    import numpy as np
    import pandas as pd

    from sb3_ad3.envs import maze_optimum

    files = sorted(p for p in out.glob("*__seed*.csv") if not p.name.endswith("__maps.csv"))
    if not files:
        return "no results"
    frame = pd.concat([pd.read_csv(p) for p in files])
    lines = [
        "| config | algorithm | noise floor | width | obstacles | seeds | "
        + " | ".join(f"return at {u // 1000}k (mean, per seed)" for u in at)
        + " | seeds reaching the goal (final) | Q - MC (final, mean over maze) | Q - V* |",
        "|" + "---|" * (9 + len(at)),
    ]
    optimum = {o: maze_optimum(TASK, obstacles=o) for o in ("block", "pass")}
    for config, (algorithm, floor, net_arch, obstacles) in CONFIGS.items():
        part = frame[frame.config == config]
        if part.empty:
            continue
        cells = []
        for u in at:
            at_u = part[part["update"] == u]
            if at_u.empty:
                cells.append("-")
                continue
            per_seed = ", ".join(f"{v:.0f}" for v in at_u.sort_values("seed").eval_return_mean)
            cells.append(f"{at_u.eval_return_mean.mean():.1f} ({per_seed})")
        final = part.sort_values("update").groupby("seed").tail(1)
        reaching = int((final.eval_return_mean > 0).sum())
        errors_mc, errors_v = [], []
        for seed in sorted(part.seed.unique()):
            maps_path = out / f"{config}__seed{seed}__maps.csv"
            if maps_path.exists():
                maps = pd.read_csv(maps_path)
                errors_mc.append(float(np.mean(maps.q - maps.mc_return)))
                errors_v.append(float(np.mean(maps.q - maps.v_star)))
        lines.append(
            f"| {config} | {algorithm} | {floor} | {list(net_arch)} | {obstacles} | {part.seed.nunique()} | "
            + " | ".join(cells)
            + f" | {reaching}/{final.seed.nunique()} | "
            + (f"{np.mean(errors_mc):+.1f}" if errors_mc else "-")
            + " | "
            + (f"{np.mean(errors_v):+.1f}" if errors_v else "-")
            + " |"
        )
    lines.append("")
    lines.append(
        f"Optimal eval return (Runout 100): {optimum['block'].eval_return:.1f} (barriers block), "
        f"{optimum['pass'].eval_return:.1f} (barriers passable)."
    )
    return "\n".join(lines)


#: the agents the jam figure shows: each algorithm under Table 1's schedule (no floor), then each with the floor
JAM_CONFIGS = ("ad3-floor0", "uad3-floor0", "uddpg-floor0", "ad3-floor0.3", "uad3-floor0.3", "uddpg-floor0.3")


def plot_jam_maps(folder: str | Path, seed: int = 0, configs: Sequence[str] = JAM_CONFIGS) -> str | None:
    """From the ``*__maps.csv`` of :func:`run_one`: per final agent on Maze1, the critic's error against
    the Monte-Carlo return of its own policy and against V*, and the policy's moves over V*."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    import pandas as pd

    from sb3_ad3.envs.maze import CELL, START_CELL, barrier_boxes, goal_cell

    folder = Path(folder)
    rows = [
        (c, pd.read_csv(folder / f"{c}__seed{seed}__maps.csv"))
        for c in configs
        if (folder / f"{c}__seed{seed}__maps.csv").exists()
    ]
    if not rows:
        return None
    fig, axes = plt.subplots(len(rows), 3, figsize=(12.5, 3.6 * len(rows)), squeeze=False)

    def maze(ax):
        for x0, y0, x1, y1 in barrier_boxes(1):
            ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="0.6", edgecolor="k", lw=0.8))
        for (column, row), text in ((goal_cell(1), "G"), (START_CELL, "S")):
            ax.add_patch(
                plt.Rectangle((column * CELL, row * CELL), CELL, CELL, facecolor="none", edgecolor="gold", lw=1.5)
            )
            ax.text((column + 0.5) * CELL, (row + 0.5) * CELL, text, ha="center", va="center", fontsize=8)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_aspect("equal")

    for (config, data), axs in zip(rows, axes, strict=True):
        for ax, column, title in (
            (axs[0], "mc_return", "Q(s, mu(s)) - MC return of mu"),
            (axs[1], "v_star", "Q(s, mu(s)) - V*(s)"),
        ):
            error = data["q"] - data[column]
            limit = max(1.0, float(np.nanpercentile(np.abs(error), 95)))
            image = ax.scatter(
                data["x"], data["y"], c=error, cmap="coolwarm", vmin=-limit, vmax=limit, s=28, marker="s"
            )
            fig.colorbar(image, ax=ax, shrink=0.85)
            maze(ax)
            ax.set_title(f"{config} seed {seed}: {title}\n(mean {error.mean():+.1f})", fontsize=8)
        ax = axs[2]
        image = ax.scatter(data["x"], data["y"], c=data["v_star"], cmap="viridis", s=28, marker="s")
        fig.colorbar(image, ax=ax, shrink=0.85, label="V*(s)")
        # every other position; an arrow of length 0.08 is a full action (a move of one step, 0.2)
        sparse = data[(np.round(data["x"] * 25).astype(int) % 2 == 0) & (np.round(data["y"] * 25).astype(int) % 2 == 0)]
        ax.quiver(
            sparse["x"], sparse["y"], sparse["ax"], sparse["ay"], angles="xy", scale_units="xy", scale=12.5, width=0.005
        )
        maze(ax)
        ax.set_title(f"{config} seed {seed}: the policy's moves over V*\n(arrow 0.08 = a full step)", fontsize=8)
    fig.tight_layout()
    fig.savefig(folder / "jam_maps.png", dpi=100)
    plt.close(fig)
    return "jam_maps.png"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--configs", default=",".join(CONFIGS))
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--updates", type=int, default=20_000)
    parser.add_argument("--eval-every", type=int, default=2_000)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--out", default=str(OUT))
    parser.add_argument("--summary", action="store_true", help="only write summary.md and the figures")
    args = parser.parse_args(argv)
    out = Path(args.out)
    if not args.summary:
        runs = [(c, int(s)) for c in args.configs.split(",") for s in args.seeds.split(",")]
        unknown = {c for c, _ in runs} - set(CONFIGS)
        if unknown:
            parser.error(f"unknown configs {sorted(unknown)}; known: {sorted(CONFIGS)}")
        todo = [r for r in runs if not (out / f"{r[0]}__seed{r[1]}.csv").exists()]
        import multiprocessing

        with ProcessPoolExecutor(max_workers=args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = {
                pool.submit(run_one, c, s, args.updates, args.eval_every, args.episodes, str(out)): (c, s)
                for c, s in todo
            }
            for future in as_completed(futures):
                result = future.result()
                print(
                    f"{result['config']} seed {result['seed']}: final {result['final']:.1f} ({result['wall_s']:.0f} s)",
                    flush=True,
                )
    text = summary(out)
    (out / "summary.md").write_text(text + "\n")
    print(text)
    try:
        plot_jam_maps(out)
    except ImportError:  # matplotlib or pandas missing: the table only
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
