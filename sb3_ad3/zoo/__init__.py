"""RL-Zoo with AD3, UAD3, UDDPG and UTD3: ``import sb3_ad3.zoo`` adds them to RL-Zoo's tables, as SBX does
(``rl_zoo3.ALGOS``, ``HYPERPARAMS_SAMPLER`` and ``HYPERPARAMS_CONVERTER``); RL-Zoo's own commands then run
them, with Table 1 as hyperparameter files in stock RL-Zoo keys (``hyperparams/<algo>.yml``, installed as
``sb3_ad3/hyperparams/``):

    python -c "import sb3_ad3.zoo; from rl_zoo3.train import train; train()" \\
        --algo ad3 --env AD3/Maze1-v1 -conf hyperparams/ad3.yml -n 2000 -params learning_starts:1000

``sb3-ad3-zoo train|enjoy|plot_train|plot_from_file|all_plots ...`` (``python -m sb3_ad3.zoo``) is RL-Zoo's own
command line (``rl_zoo3.cli``) after this registration and a few checks: an unknown env id, a malformed or
unknown ``-params`` entry, a missing ``--conf-file``, and an ``enjoy`` without a model to load are one-line
errors naming the nearest valid value; ``train`` prints the run's size and an estimate of its duration, and
sets one torch thread (``--num-threads N`` sets N). ``--version`` prints the versions of sb3-ad3, SB3, torch
and RL-Zoo. The guide: https://github.com/sb3-ad3/sb3-ad3/blob/main/docs/zoo.md
"""

from __future__ import annotations

from sb3_ad3 import AD3, UAD3, UDDPG, UTD3
from sb3_ad3.common.yaml_entry import hyperparams_path

__all__ = ["PAPER_ALGOS", "hyperparams_path", "main", "register"]

#: our algorithms, under the names RL-Zoo's ``--algo`` takes
PAPER_ALGOS: dict[str, type] = {"ad3": AD3, "uad3": UAD3, "uddpg": UDDPG, "utd3": UTD3}


def register() -> None:
    """Add our algorithms, samplers and converters to RL-Zoo's tables (one dict each, shared by every RL-Zoo
    module that imported it). Idempotent; importing this package calls it."""
    try:
        from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
        from rl_zoo3.utils import ALGOS
    except ImportError as error:
        raise ImportError(f"sb3_ad3.zoo needs RL-Zoo: pip install 'sb3-ad3[zoo]' ({error})") from error

    from sb3_ad3.zoo.samplers import CONVERTERS, SAMPLERS

    ALGOS.update(PAPER_ALGOS)
    HYPERPARAMS_SAMPLER.update(SAMPLERS)
    HYPERPARAMS_CONVERTER.update(CONVERTERS)


def main() -> None:
    """The ``sb3-ad3-zoo`` command."""
    from sb3_ad3.zoo.cli import main as cli_main

    cli_main()


register()
