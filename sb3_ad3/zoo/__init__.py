"""RL-Zoo front end: AD3, UAD3, UDDPG and UTD3 as RL-Zoo algorithms, with the paper's Table 1 as YAML.

    sb3-ad3-zoo train --algo ad3 --env Pendulum-v1 -n 6000 -params learning_starts:1000 --eval-episodes 10
                                                                   # a short run: about 4 minutes
    sb3-ad3-zoo train --algo uad3 --env AD3/Maze1-v1 -n 400000     # 2,000 iterations of 200 agents
    sb3-ad3-zoo train --algo ad3 --env Pendulum-v1                 # Table 1's full budget: many hours
    sb3-ad3-zoo train --algo td3 --env AD3/RobotArm3-v1            # the baseline, also from Table 1
    sb3-ad3-zoo train --algo ad3 --env Pendulum-v1 -n 20000 -params learning_starts:1000 -optimize --n-trials 20
    sb3-ad3-zoo enjoy --algo ad3 --env Pendulum-v1 --no-render
    sb3-ad3-zoo record_video --algo ad3 --env Pendulum-v1 -n 200
    sb3-ad3-zoo plot_from_file | plot_train | all_plots ...          # RL-Zoo's plotting scripts
    python -m sb3_ad3.zoo ...                                       # the same

Every command is RL-Zoo's own (``rl_zoo3.train``, ``rl_zoo3.enjoy``, ...), with every option it
has; this package registers our algorithms, samplers and hyperparameter files, and changes these defaults:

- One torch thread (``--num-threads 1``; on these small networks several times faster than torch's
  default): ``--num-threads N`` sets N, ``--num-threads -1`` keeps torch's default.
- Before training, ``train`` prints the run's size (timesteps, updates, evaluations and episodes, episode
  lengths) and an estimate of its duration on this machine from a timed probe of a few seconds.
- ``train`` refuses a run that would do no gradient update (``-n`` at most ``learning_starts``, or less than
  one iteration of the virtual agents); ``--allow-no-updates`` runs it anyway. A ``-params`` key the
  algorithm does not take is named first, with the closest one. A run that fails before training (while
  the model is built, or at the start of ``learn``, e.g. ``-tb`` without tensorboard) leaves no run folder
  behind.
- Checkpoints: ``--checkpoint-every N`` (updates), ``--resume-checkpoint PATH`` continues a run exactly
  (https://github.com/sb3-ad3/sb3-ad3/blob/main/docs/checkpoints.md). Ctrl-C stops at the end of the iteration
  with a checkpoint, saves the model, prints the command that resumes the run and exits with status 130.
- Default hyperparameters: ``hyperparams/<algo>.yml`` of this package (installed as
  ``sb3_ad3/hyperparams/``) for ad3, uad3, uddpg, utd3, and for td3/ddpg when the env is one of the
  paper's tasks (else RL-Zoo's own files). An explicit ``--conf-file`` wins; ``--conf-file paper`` and
  ``--conf-file zoo`` pick ours or RL-Zoo's.
- The paper's evaluation protocol as default on its tasks: ``--eval-freq 500 --eval-episodes 100``
  and evaluation episodes of at most Table 1's Runout steps (``max_episode_steps`` of the eval env);
  ``enjoy`` and ``record_video`` run episodes of at most Runout steps too (``--env-kwargs
  max_episode_steps:N`` sets your own).
- The YAML entry's noise, ``policy_kwargs`` and ``callback`` are built by
  :mod:`sb3_ad3.common.yaml_entry` (as for the benchmarks): exploration noise ``noise_type:
  decaying-normal`` (:class:`sb3_ad3.DecayingNormalActionNoise`) with ``noise_std``, ``noise_std_units``
  (``scaled`` as RL-Zoo, or ``action``), ``noise_decay``, ``noise_min_std``; ``noise_std_units: action``
  works for RL-Zoo's ``normal`` and ``ornstein-uhlenbeck`` too; a ``policy_kwargs`` string is parsed, not
  run.
- Fixes on our side for RL-Zoo rough edges: models of our replay-buffer algorithms are loaded
  with ``buffer_size=1`` by ``enjoy``/``record_video``; an Optuna trial with ``noise_type: None``
  reloads; ``--trial-id 0`` loads trial 0 (RL-Zoo skips a falsy id); ``-optimize`` evaluates
  UAD3/UDDPG/UTD3 ``--n-evaluations`` times (their callbacks run once per iteration, not per timestep).

The guide, with tuning studies and checkpoints: https://github.com/sb3-ad3/sb3-ad3/blob/main/docs/zoo.md
"""

from __future__ import annotations

from typing import Any

from sb3_ad3.zoo import sizing
from sb3_ad3.zoo.cli import (
    ALLOW_NO_UPDATES,
    CHECKPOINT_EVERY,
    DEFAULT_NUM_THREADS,
    RESUME_CHECKPOINT,
    checkpoint_options,
    describe_episodes,
    enjoy_argv,
    main,
    train_argv,
)
from sb3_ad3.zoo.cli import _peek as _peek  # (the tests read the options the front end peeks at)
from sb3_ad3.zoo.config import (
    BASELINE_ALGOS,
    HYPERPARAMS_DIR,
    NOISE_UNITS,
    OUR_NOISE_KEYS,
    PAPER_ALGOS,
    PAPER_ENV_IDS,
    PAPER_EVAL_EPISODES,
    PAPER_EVAL_FREQ,
    NoUpdatesError,
    ZooError,
    decaying_noise,
    describe_noise,
    hyperparams_path,
    resolve_config,
    uses_paper_protocol,
)
from sb3_ad3.zoo.registry import inference_loading, register
from sb3_ad3.zoo.sizing import Rates, RunSize, probe_rates, run_size

#: names of the modules that import RL-Zoo, given on first use (RL-Zoo is the optional ``zoo`` extra)
_WITH_RL_ZOO = {
    "ZooExperimentManager": "sb3_ad3.zoo.manager",
    "UnsupportedEnvError": "sb3_ad3.zoo.manager",
    "VirtualAgentsTrialEvalCallback": "sb3_ad3.zoo.tuning",
}

__all__ = [
    "ALLOW_NO_UPDATES",
    "BASELINE_ALGOS",
    "CHECKPOINT_EVERY",
    "DEFAULT_NUM_THREADS",
    "HYPERPARAMS_DIR",
    "NOISE_UNITS",
    "OUR_NOISE_KEYS",
    "PAPER_ALGOS",
    "PAPER_ENV_IDS",
    "PAPER_EVAL_EPISODES",
    "PAPER_EVAL_FREQ",
    "RESUME_CHECKPOINT",
    "NoUpdatesError",
    "Rates",
    "RunSize",
    "ZooError",
    "checkpoint_options",
    "decaying_noise",
    "describe_episodes",
    "describe_noise",
    "enjoy_argv",
    "hyperparams_path",
    "inference_loading",
    "main",
    "probe_rates",
    "register",
    "resolve_config",
    "run_size",
    "sizing",
    "train_argv",
    "uses_paper_protocol",
    *_WITH_RL_ZOO,
]


def __getattr__(name: str) -> Any:
    if name in _WITH_RL_ZOO:
        import importlib

        return getattr(importlib.import_module(_WITH_RL_ZOO[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
