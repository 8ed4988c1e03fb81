"""The width study: the same runs at [64, 64], [256, 256] and [400, 300] networks, side by side.

    python -m benchmarks.width_study            # figure and table in benchmarks/results/width/figures

Its three ends are three presets with identical settings but the networks (see ``benchmarks.presets``):
``medium`` ([64, 64], 30,000 updates, cut at the others' 20,000), ``width`` ([256, 256]) and ``wide`` (the YAMLs'
[400, 300]); TD3, AD3, UAD3 and UDDPG on Maze3 and RobotArm2, seeds 0-2.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import plots
from benchmarks.presets import PRESETS, WIDE_UPDATES, WIDTH_TASKS
from benchmarks.verdicts import calibration_note, seed_count, study_folders

#: width label -> the preset that ran it
WIDTHS = {"[64, 64]": "medium", "[256, 256]": "width", "[400, 300]": "wide"}


def main(argv: Sequence[str] | None = None) -> int:
    results, out = study_folders(__doc__, "width", argv)
    # the widths whose preset has finished runs (the figures folder lives in the width preset's own folder)
    folders = {label: [results / preset] for label, preset in WIDTHS.items() if plots.finished_runs(results / preset)}
    scores = plots.width_scores(folders, WIDTH_TASKS, PRESETS["width"].algorithms, WIDE_UPDATES)
    scores.to_csv(out / "width_scores.csv", index=False)
    name = plots.width_figure(scores, list(WIDTHS), out)
    counts = scores.groupby("width").size().to_dict()
    lines = [
        "# Width study",
        "",
        f"Final return (mean of the last {plots.LAST} evaluations, at {WIDE_UPDATES:,} updates), per task and "
        f"width; runs per width: {counts}. Differences: raw final return, 95% Welch interval over seeds.",
        "",
        *plots.width_table(scores, list(WIDTHS)),
        "",
        *calibration_note(seed_count(scores)),
    ]
    (out / "width_study.md").write_text("\n".join(lines))
    print(f"wrote {name} and width_study.md in {out} ({len(scores)} runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
