"""The mazes' ground truth at a fine resolution, checked in the real env: ``benchmarks/results/maze_optimum.csv``.

    python -m benchmarks.maze_optimum                       # resolution 200, 64 headings x 2 step lengths

For each maze and obstacle reading, under Table 1's gamma (0.9): V*(start) (mean over the start cell), the best
return of a policy that never reaches the goal, the planner's predicted evaluation return (Runout 100 steps,
undiscounted) and steps to the goal; then the planner's greedy policy run in the real env for ``--episodes``
episodes: the mean undiscounted return, the mean discounted return and the fraction that reached the goal.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np

OUT = Path(__file__).resolve().parent / "results" / "maze_optimum.csv"


def main(argv=None) -> int:
    from sb3_ad3.envs import make_eval_env, maze_optimum

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--resolution", type=int, default=200)
    parser.add_argument("--directions", type=int, default=64)
    parser.add_argument("--gamma", type=float, default=0.9)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--out", default=str(OUT))
    args = parser.parse_args(argv)
    rows = []
    for obstacles in ("block", "pass"):
        for lines in (1, 2, 3):
            task = f"AD3/Maze{lines}-v1"
            started = time.time()
            optimum = maze_optimum(
                task, args.gamma, resolution=args.resolution, n_directions=args.directions, obstacles=obstacles
            )
            env = make_eval_env(task, obstacles=obstacles)
            returns, discounted, reached = [], [], []
            for episode in range(args.episodes):
                obs, _ = env.reset(seed=episode)
                total = value = 0.0
                t, terminated, truncated = 0, False, False
                while not (terminated or truncated):
                    obs, reward, terminated, truncated, _ = env.step(optimum.predict(obs))
                    total += reward
                    value += args.gamma**t * reward
                    t += 1
                returns.append(total)
                discounted.append(value)
                reached.append(terminated)
            rows.append(
                {
                    "task": task,
                    "obstacles": obstacles,
                    "gamma": args.gamma,
                    "resolution": args.resolution,
                    "directions": args.directions,
                    "v_star_start": round(optimum.start_value, 3),
                    "never_reaching_start": round(optimum.never_reaching_start_value, 3),
                    "predicted_eval_return": round(optimum.eval_return, 3),
                    "steps_to_goal": optimum.steps_to_goal,
                    "greedy_eval_return": round(float(np.mean(returns)), 3),
                    "greedy_discounted_return": round(float(np.mean(discounted)), 3),
                    "greedy_reached_frac": float(np.mean(reached)),
                    "episodes": args.episodes,
                    "planner_s": round(time.time() - started, 1),
                }
            )
            print(rows[-1], flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
