"""Benchmark grids: which algorithms on which tasks, with which budgets, built from the shipped YAML files.

Every run starts from the Table 1 entry of ``hyperparams/<algo>.yml`` for its task (the files
``sb3-ad3-zoo`` trains with); a preset then overrides only budgets and sizes:

- ``quick``: sized for a 2-core machine in under 40 minutes (see ``benchmarks/README.md``).
- ``medium``: the tasks where the paper's algorithms separate (Figs. 2-4, 7), 30,000 updates per run, sized for
  a 2-core machine in about 150 minutes with ``--jobs 2``.
- ``wide``: the medium preset's protocol at the networks the YAMLs ship ([400, 300]), on the tasks whose
  medium verdicts turn on the width (Maze2, Maze3, RobotArm2), 20,000 updates per run.
- ``arm``: Fig. 3 at the YAMLs' networks: the five paper algorithms on ``AD3/RobotArm{2..7}-v1`` (the goal box of
  the public robot-arm tutorial), the wide preset's protocol and budget; 2, 4 and 6 sections run first.
- ``control``: Figs. 2(a), 4, 5 and 7(c) at the YAMLs' networks: the five paper algorithms on Pendulum, Acrobot,
  MountainCar (Fig. 5, first), Maze1 and CartPole, the wide preset's protocol; 20,000 updates, CartPole 30,000.
- ``delay``: TD3 at policy delay 1 (``td3-delay1``) on the control preset's tasks where AD3 and UAD3 converged
  faster than TD3 (Pendulum, Acrobot, Maze1), the control preset's settings: whether that speed is the combined
  critic's or TD3's delay (at 20,000 updates TD3's actor gets 10,000 updates to the others' 20,000).
- ``width``: the middle of the width study, [256, 256], for TD3, AD3, UAD3 and UDDPG on Maze3 and RobotArm2,
  with the wide preset's budget (its ends: ``medium`` at [64, 64], ``wide`` at [400, 300]).
- ``paper``: Table 1 as it stands: full Train_num, learning starts when the memory is full, the
  YAML's networks, 100 test episodes and 10,000 value states every 500 updates.
- ``cartpole``: the ``paper`` preset's CartPole slice, Table 1 as given (100,000 updates, a full memory before
  learning, Max_EPS 500, Runout 1000, the YAMLs' networks), the five paper algorithms, 3 seeds; the one departure
  (ours) is the Monte-Carlo truth every 2,500 updates instead of at every evaluation.
- ``arm6``: Fig. 3(c) five times longer: the five paper algorithms on ``AD3/RobotArm6-v1`` to 100,000 updates (12.5% of
  Train_num), the arm preset's protocol otherwise; read at 20,000, 50,000 and 100,000 updates (``benchmarks.budgets``).
- ``ablation``: is the adaptive weight worth its cost: AD3, its two ablations (``ad3-fixed``, ``ad3-min``) and TD3 on
  Acrobot and RobotArm5-v1, the two tasks where AD3 beats TD3 at [400, 300]; the control and arm presets' settings.
- ``tiny``: a smoke test (tests and trying the runner).

Algorithm labels: ``ddpg``, ``td3`` (SB3's own, with ``NoiseDecayCallback`` from their YAML), ``ad3``,
``uad3``, ``uddpg``, ``utd3`` (TD3 on the virtual agents, not one of the paper's five), ``ad3-proof``
(AD3 with ``sign_rule="proof"``), ``td3-delay1`` (TD3 with the actor and targets updated every update, as our AD3,
UAD3 and UDDPG do, instead of TD3's own every second), ``ad3-fixed`` (AD3 with lambda fixed at 0.5, the weight head not
trained), ``ad3-min`` (AD3 with the actor on min(Q1, Q2), as TD3's, the weight head not trained), ``tqc``
(sb3-contrib, an outside reference: Table 1's shared values from ``td3.yml``, TQC's own entropy-driven exploration).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

import yaml

import sb3_ad3
from sb3_ad3.common.yaml_entry import hyperparams_path, learns_from_virtual_agents, noise_keys, parse_kwargs

#: algorithm label -> (YAML file it reads, class path, extra constructor kwargs)
ALGORITHMS: dict[str, tuple[str, str, dict[str, Any]]] = {
    "ddpg": ("ddpg", "stable_baselines3:DDPG", {}),
    "td3": ("td3", "stable_baselines3:TD3", {}),
    "ad3": ("ad3", "sb3_ad3:AD3", {}),
    "uad3": ("uad3", "sb3_ad3:UAD3", {}),
    "uddpg": ("uddpg", "sb3_ad3:UDDPG", {}),
    "utd3": ("utd3", "sb3_ad3:UTD3", {}),
    "ad3-proof": ("ad3", "sb3_ad3:AD3", {"sign_rule": "proof"}),
    "td3-delay1": ("td3", "stable_baselines3:TD3", {"policy_delay": 1}),
    "ad3-fixed": ("ad3", "sb3_ad3:AD3", {"actor_objective": "fixed", "fixed_weight": 0.5}),
    "ad3-min": ("ad3", "sb3_ad3:AD3", {"actor_objective": "min"}),
    "tqc": ("td3", "sb3_contrib:TQC", {}),
}
#: the algorithms the paper compares (the aggregate statistics use these)
PAPER_ALGORITHMS = ("ddpg", "td3", "ad3", "uad3", "uddpg")
#: evaluations averaged into a run's final return (the studies' and the runner's)
LAST = 3
#: algorithms trained on IID virtual agents (one iteration = n_samples timesteps): those of our classes that
#: are (SB3's and sb3-contrib's never are, and are not imported here)
UNBIASED = tuple(
    label
    for label, (_, path, _) in ALGORITHMS.items()
    if path.startswith("sb3_ad3:") and learns_from_virtual_agents(getattr(sb3_ad3, path.split(":")[1]))
)
#: TQC's own parameters (sb3-contrib defaults except n_critics, 5 -> 2, as many critics as TD3/AD3)
TQC_KWARGS: dict[str, Any] = {"top_quantiles_to_drop_per_net": 2, "ent_coef": "auto"}
TQC_POLICY_KWARGS: dict[str, Any] = {"n_critics": 2, "n_quantiles": 25}
#: keys of the Table 1 entries that are TD3's, not TQC's
_NOT_TQC = (
    "policy_delay",
    "target_policy_noise",
    "target_noise_clip",
    "callback",
    "noise_type",
    "noise_std",
    "noise_std_units",
    "noise_decay",
    "noise_min_std",
)
#: keys of the final step's info averaged over test episodes, per task (Fig. 4)
INFO_KEYS: dict[str, tuple[str, ...]] = {"AD3/CartPoleContinuous-v0": ("distance", "average_velocity")}


@dataclass(frozen=True)
class Borrowed:
    """Runs a preset takes from another preset's results folder instead of running them: the same settings, run
    at an earlier commit (the preset that borrows says which and what changed in between)."""

    preset: str
    algorithms: tuple[str, ...]
    tasks: tuple[str, ...]
    seeds: tuple[int, ...]

    def holds(self, run: tuple[str, str, int]) -> bool:
        return run[0] in self.algorithms and run[1] in self.tasks and run[2] in self.seeds


@dataclass(frozen=True)
class Preset:
    """A grid and its budgets. ``updates`` is per task (Table 1's Train_num for ``paper``)."""

    name: str
    algorithms: tuple[str, ...]
    tasks: tuple[str, ...]
    seeds: tuple[int, ...]
    updates: dict[str, int]
    #: tasks each algorithm runs on, when not all (``tqc`` and ``ad3-proof`` in ``quick``)
    algorithm_tasks: dict[str, tuple[str, ...]] = field(default_factory=dict)
    eval_freq: int = 500
    eval_episodes: int = 100
    n_states: int = 10_000
    #: the Monte-Carlo truth of the value estimates only at updates that are multiples of this (None: at every
    #: evaluation); the estimates themselves are measured at every evaluation
    truth_every: int | None = None
    #: None keeps the YAML's (Table 1: learning starts when the memory is full)
    learning_starts: int | None = None
    #: None keeps the YAML's networks; else actor and critic hidden layers for every algorithm
    net_arch: tuple[int, ...] | None = None
    description: str = ""
    #: a smoke test: its results go to a temporary folder unless ``--out`` is given (``benchmarks.run``)
    scratch: bool = False
    #: runs of the grid taken from other presets' results (never run by this preset)
    borrowed: tuple[Borrowed, ...] = ()

    def source(self, run: tuple[str, str, int]) -> str:
        """The preset whose results folder holds ``run``: the lender of a borrowed run, else this preset."""
        for lender in self.borrowed:
            if lender.holds(run):
                return lender.preset
        return self.name

    def grid(self) -> list[tuple[str, str, int]]:
        """Every ``(algorithm, task, seed)`` of the preset, in a fixed order."""
        runs = []
        for task in self.tasks:
            for algorithm in self.algorithms:
                if task not in self.algorithm_tasks.get(algorithm, self.tasks):
                    continue
                for seed in self.seeds:
                    runs.append((algorithm, task, seed))
        return runs


# Table 1's Train_num (updates) per task
TRAIN_NUM: dict[str, int] = {
    **{f"AD3/Maze{k}-v1": 800_000 for k in (1, 2, 3)},
    **{f"AD3/RobotArm{k}-v0": 800_000 for k in range(2, 8)},
    **{f"AD3/RobotArm{k}-v1": 800_000 for k in range(2, 8)},
    "AD3/CartPoleContinuous-v0": 100_000,
    "AD3/AcrobotContinuous-v0": 800_000,
    "MountainCarContinuous-v0": 800_000,
    "Pendulum-v1": 800_000,
}

#: the paper's 13 tasks, the arm at v1 (its v0 keeps Table 1's budget in TRAIN_NUM for the older presets)
PAPER_TASKS = tuple(task for task in TRAIN_NUM if not (task.startswith("AD3/RobotArm") and task.endswith("-v0")))

#: the tasks where the paper's algorithms separate (Figs. 2-4, 7)
MEDIUM_TASKS = (
    "AD3/Maze1-v1",
    "AD3/Maze2-v1",
    "AD3/Maze3-v1",
    "AD3/RobotArm2-v0",
    "AD3/RobotArm6-v0",
    "AD3/CartPoleContinuous-v0",
)

#: the tasks whose medium verdicts may turn on the width ([64, 64] there), and their budget at the YAMLs' width
WIDE_TASKS = ("AD3/Maze2-v1", "AD3/Maze3-v1", "AD3/RobotArm2-v0")
WIDE_UPDATES = 20_000
#: the width study's tasks: the two verdicts that contradict the paper most at [64, 64]
WIDTH_TASKS = ("AD3/Maze3-v1", "AD3/RobotArm2-v0")

#: Fig. 3 at the networks we ship: the arm with the tutorial's goal box (v1), 2, 4 and 6 sections first, so that the
#: first half of the grid already spans the figure's range
ARM_TASKS = tuple(f"AD3/RobotArm{k}-v1" for k in (2, 4, 6, 3, 5, 7))

#: Figs. 2(a), 4, 5 and 7(c) at the networks we ship: Fig. 5's three tasks first (they never ran in another preset),
#: Pendulum first of them (Fig. 7(c) too), then Maze1 (Fig. 2(a)) and CartPole (Fig. 4)
CONTROL_TASKS = (
    "Pendulum-v1",
    "AD3/AcrobotContinuous-v0",
    "MountainCarContinuous-v0",
    "AD3/Maze1-v1",
    "AD3/CartPoleContinuous-v0",
)
#: the control preset's budgets: the wide preset's; CartPole (Table 1's Train_num 100,000, not 800,000) the medium
#: preset's 30,000, so that its medium verdicts differ from these in the width alone (measured slice: a CartPole
#: update costs what the other tasks' do, and its test episodes grow to Runout's 1,000 steps as the pole stays up)
CONTROL_UPDATES = {**{task: WIDE_UPDATES for task in CONTROL_TASKS}, "AD3/CartPoleContinuous-v0": 30_000}
CARTPOLE = "AD3/CartPoleContinuous-v0"
#: the cartpole preset's Monte-Carlo truth interval (updates): our choice, every 5th evaluation. At 10,000 states
#: and [400, 300] a truth costs about 3 s per state set once the pole stays up (66 steps of 10,000 rollouts), three
#: sets per evaluation: at every evaluation it would cost more than the training of TD3
CARTPOLE_TRUTH_EVERY = 2_500
#: the control tasks on which AD3 and UAD3 converged faster than TD3 (its policy delay of 2 the suspect)
DELAY_TASKS = ("Pendulum-v1", "AD3/AcrobotContinuous-v0", "AD3/Maze1-v1")

#: Fig. 3(c) at a longer horizon: 6 sections, the arm preset's protocol, 100,000 updates
ARM6 = "AD3/RobotArm6-v1"
ARM6_UPDATES = 100_000
#: the ablation preset's tasks: where AD3's final return was above TD3's outside the percentile interval then used
#: at [400, 300] (control and arm grids)
ABLATION_TASKS = ("AD3/AcrobotContinuous-v0", "AD3/RobotArm5-v1")
#: fresh seeds (our choice): the tasks were chosen for what seeds 0-2 did there, so the same seeds would meet the
#: differences they were chosen for again (same initial networks and env draws); 3-5 replicate them independently
ABLATION_SEEDS = (3, 4, 5)

#: the protocol of the presets shorter than Table 1's budget: the paper's evaluation every 500 updates with 100
#: test episodes, 2,000 value states, learning from 1,000 transitions (Table 1 waits for a full memory)
SHORT_PROTOCOL: dict[str, Any] = {"eval_freq": 500, "eval_episodes": 100, "n_states": 2_000, "learning_starts": 1_000}

#: the decisive grid (registered in benchmarks/results/decisive/PLAN.md before its first run): the paper's own
#: contrasts at 5 seeds on the arm and control presets' 11 tasks, at their settings
DECISIVE_TASKS = (
    "Pendulum-v1",
    "AD3/RobotArm2-v1",
    "AD3/AcrobotContinuous-v0",
    "AD3/RobotArm5-v1",
    "MountainCarContinuous-v0",
    "AD3/RobotArm3-v1",
    "AD3/Maze1-v1",
    "AD3/RobotArm6-v1",
    "AD3/CartPoleContinuous-v0",
    "AD3/RobotArm4-v1",
    "AD3/RobotArm7-v1",
)
DECISIVE_ALGORITHMS = ("td3", "ad3", "ad3-fixed", "uddpg", "utd3", "uad3")
#: seeds 0-2 of the four algorithms the arm and control grids ran, and the ablation grid's seeds 3-4 of TD3, AD3 and
#: AD3-fixed on its two tasks (its seed 5 is outside the plan's 0-4)
DECISIVE_BORROWED = (
    Borrowed("arm", ("td3", "ad3", "uddpg", "uad3"), ARM_TASKS, (0, 1, 2)),
    Borrowed("control", ("td3", "ad3", "uddpg", "uad3"), CONTROL_TASKS, (0, 1, 2)),
    Borrowed("ablation", ("td3", "ad3", "ad3-fixed"), ABLATION_TASKS, (3, 4)),
)

PRESETS: dict[str, Preset] = {
    "quick": Preset(
        name="quick",
        algorithms=("ddpg", "td3", "ad3", "uad3", "uddpg", "tqc", "ad3-proof"),
        tasks=("Pendulum-v1", "AD3/Maze1-v1", "AD3/RobotArm2-v0"),
        seeds=(0, 1, 2),
        updates={"Pendulum-v1": 8_000, "AD3/Maze1-v1": 6_000, "AD3/RobotArm2-v0": 6_000},
        algorithm_tasks={"tqc": ("Pendulum-v1", "AD3/Maze1-v1"), "ad3-proof": ("Pendulum-v1",)},
        **SHORT_PROTOCOL,
        net_arch=(64, 64),
        description="3 tasks, 6-8k updates (0.75-1% of Train_num), [64,64], learning from 1,000 transitions, "
        "2,000 value states",
    ),
    "paper": Preset(
        name="paper",
        algorithms=("ddpg", "td3", "ad3", "uad3", "uddpg", "tqc", "ad3-proof"),
        tasks=PAPER_TASKS,
        seeds=tuple(range(5)),
        updates={task: TRAIN_NUM[task] for task in PAPER_TASKS},
        algorithm_tasks={"ad3-proof": ("Pendulum-v1", "AD3/Maze1-v1", "AD3/RobotArm2-v1")},
        description="Table 1 as given: full Train_num, learning when the memory is full, the YAML networks",
    ),
    "medium": Preset(
        name="medium",
        algorithms=("ddpg", "td3", "ad3", "uad3", "uddpg", "tqc"),
        tasks=MEDIUM_TASKS,
        seeds=(0, 1, 2),
        updates={task: 30_000 for task in MEDIUM_TASKS},
        algorithm_tasks={"tqc": ("AD3/Maze1-v1", "AD3/Maze2-v1", "AD3/Maze3-v1")},
        **SHORT_PROTOCOL,
        net_arch=(64, 64),
        description="the paper's separations: 3 mazes, RobotArm2 and 6, CartPole; 30k updates (3.75% of Train_num; "
        "30% of CartPole's), [64,64], learning from 1,000 transitions, 2,000 value states",
    ),
    "wide": Preset(
        name="wide",
        algorithms=PAPER_ALGORITHMS,
        tasks=WIDE_TASKS,
        seeds=(0, 1, 2),
        updates={task: WIDE_UPDATES for task in WIDE_TASKS},
        **SHORT_PROTOCOL,
        net_arch=None,
        description="the medium preset at the YAMLs' own networks ([400, 300]): Maze2, Maze3, RobotArm2; 20k updates "
        "(2.5% of Train_num), learning from 1,000 transitions, 2,000 value states",
    ),
    "arm": Preset(
        name="arm",
        algorithms=PAPER_ALGORITHMS,
        tasks=ARM_TASKS,
        seeds=(0, 1, 2),
        updates={task: WIDE_UPDATES for task in ARM_TASKS},
        **SHORT_PROTOCOL,
        net_arch=None,
        description="Fig. 3 at the YAMLs' own networks ([400, 300]): RobotArm2-7 at v1 (the tutorial's goal box, side "
        "0.2), 20k updates (2.5% of Train_num), learning from 1,000 transitions, 2,000 value states",
    ),
    "control": Preset(
        name="control",
        algorithms=PAPER_ALGORITHMS,
        tasks=CONTROL_TASKS,
        seeds=(0, 1, 2),
        updates=CONTROL_UPDATES,
        **SHORT_PROTOCOL,
        net_arch=None,
        description="Figs. 2(a), 4, 5, 7(c) at the YAMLs' own networks ([400, 300]): Pendulum, Acrobot, MountainCar, "
        "Maze1 (20k updates, 2.5% of Train_num), CartPole (30k, 30%); learning from 1,000 transitions, 2,000 value "
        "states",
    ),
    "delay": Preset(
        name="delay",
        algorithms=("td3-delay1",),
        tasks=DELAY_TASKS,
        seeds=(0, 1, 2),
        updates={task: CONTROL_UPDATES[task] for task in DELAY_TASKS},
        **SHORT_PROTOCOL,
        net_arch=None,
        description="TD3 at policy delay 1 on Pendulum, Acrobot and Maze1, the control preset's settings ([400, 300], "
        "20k updates): compared with the control runs",
    ),
    "cartpole": Preset(
        name="cartpole",
        algorithms=PAPER_ALGORITHMS,
        tasks=(CARTPOLE,),
        seeds=(0, 1, 2),
        updates={CARTPOLE: TRAIN_NUM[CARTPOLE]},
        eval_freq=500,
        eval_episodes=100,
        n_states=10_000,
        truth_every=CARTPOLE_TRUTH_EVERY,
        learning_starts=None,
        net_arch=None,
        description="Figs. 4 and 7(a) at Table 1's budget: CartPole, 100k updates (all of Train_num), learning once "
        "the 50,000-transition memory is full, Max_EPS 500, Runout 1000, 100 test episodes and value estimates over "
        "10,000 states every 500 updates, the YAMLs' [400, 300]. One departure, ours: the Monte-Carlo truth of the "
        "value estimates (not in the paper) every 2,500 updates, not 500. Sized from a measured slice at about "
        "5.3 h with --jobs 2 and the machine to itself (measured: 45,841 run-seconds summed, 12.7 h; the runs "
        "spanned several sittings)",
    ),
    "arm6": Preset(
        name="arm6",
        algorithms=PAPER_ALGORITHMS,
        tasks=(ARM6,),
        seeds=(0, 1, 2),
        updates={ARM6: ARM6_UPDATES},
        **SHORT_PROTOCOL,
        net_arch=None,
        description="Fig. 3(c) five times longer: RobotArm6-v1 to 100k updates (12.5% of Train_num), the arm preset's "
        "protocol otherwise ([400, 300], learning from 1,000 transitions, 2,000 value states); read at 20k, 50k and "
        "100k. Sized from the arm grid's RobotArm6 runs (8,963 s for the 15 runs of 20k, both cores busy): about "
        "6.2 h with --jobs 2 (measured: 41,183 run-seconds summed, 11.4 h; 6.5 h from the first start to the last "
        "end); run with --checkpoint-every 5000 (each run lasts hours)",
    ),
    "ablation": Preset(
        name="ablation",
        algorithms=("td3", "ad3", "ad3-fixed", "ad3-min"),
        tasks=ABLATION_TASKS,
        seeds=ABLATION_SEEDS,
        updates={task: WIDE_UPDATES for task in ABLATION_TASKS},
        **SHORT_PROTOCOL,
        net_arch=None,
        description="AD3 against its ablations, lambda fixed at 0.5 (ad3-fixed) and the actor on min(Q1, Q2) "
        "(ad3-min), and TD3, on Acrobot and RobotArm5-v1, the control and arm presets' settings ([400, 300], 20k "
        "updates, learning from 1,000 transitions, 2,000 value states), all at one commit; seeds 3-5, not the 0-2 that "
        "chose the tasks",
    ),
    "decisive": Preset(
        name="decisive",
        algorithms=DECISIVE_ALGORITHMS,
        tasks=DECISIVE_TASKS,
        seeds=(0, 1, 2, 3, 4),
        updates={**{task: WIDE_UPDATES for task in ARM_TASKS}, **CONTROL_UPDATES},
        **SHORT_PROTOCOL,
        net_arch=None,
        borrowed=DECISIVE_BORROWED,
        description="the paper's contrasts at 5 seeds (registered in results/decisive/PLAN.md): TD3, AD3, AD3-fixed, "
        "UDDPG, UTD3 and UAD3 on the arm and control presets' 11 tasks at their settings ([400, 300], 20k updates, "
        "2.5% of Train_num; CartPole 30k, 30%; learning from 1,000 transitions, 2,000 value states); seeds 0-2 of "
        "TD3, AD3, UDDPG and UAD3 from the arm and control grids, seeds 3-4 of TD3, AD3 and AD3-fixed on Acrobot and "
        "RobotArm5-v1 from the ablation grid",
    ),
    "width": Preset(
        name="width",
        algorithms=("td3", "ad3", "uad3", "uddpg"),
        tasks=WIDTH_TASKS,
        seeds=(0, 1, 2),
        updates={task: WIDE_UPDATES for task in WIDTH_TASKS},
        **SHORT_PROTOCOL,
        net_arch=(256, 256),
        description="the width study's middle: [256, 256] on Maze3 and RobotArm2, the wide preset's settings",
    ),
    "tiny": Preset(
        name="tiny",
        algorithms=("ad3", "td3", "uad3"),
        tasks=("Pendulum-v1",),
        seeds=(0, 1),
        updates={"Pendulum-v1": 200},
        eval_freq=100,
        eval_episodes=4,
        n_states=200,
        learning_starts=100,
        net_arch=(16, 16),
        description="smoke test",
        scratch=True,
    ),
}


def table1_entry(algorithm: str, task: str) -> dict[str, Any]:
    """The YAML entry (Table 1 settings) an algorithm label starts from, as a fresh dict."""
    yaml_algo = ALGORITHMS[algorithm][0]
    with open(hyperparams_path(yaml_algo)) as file:
        entries = yaml.safe_load(file)
    if task not in entries:
        raise ValueError(f"hyperparams/{yaml_algo}.yml has no entry for {task!r}")
    # the file's noise callback as the noise keys; td3 and ddpg keep the callback, which decays their noise
    return noise_keys(copy.deepcopy(entries[task]), self_decaying=yaml_algo not in ("td3", "ddpg"))


def run_settings(preset: Preset, algorithm: str, task: str) -> dict[str, Any]:
    """The hyperparameters of one run: the YAML entry with the preset's overrides.

    The result is plain data (it goes into the results' metadata) and what :func:`benchmarks.run.build_model`
    turns into a model. ``n_timesteps`` counts what ``learn`` needs for ``preset.updates[task]`` updates.
    """
    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algorithm!r}; known: {sorted(ALGORITHMS)}")
    hp = table1_entry(algorithm, task)
    hp.update(ALGORITHMS[algorithm][2])
    policy_kwargs = parse_kwargs(hp.get("policy_kwargs"))  # a mapping, or RL-Zoo's "dict(...)" text
    if algorithm == "tqc":
        for key in _NOT_TQC:
            hp.pop(key, None)
        hp.update(TQC_KWARGS)
        policy_kwargs = {"net_arch": policy_kwargs.get("net_arch"), **TQC_POLICY_KWARGS}
    if preset.net_arch is not None:
        policy_kwargs["net_arch"] = list(preset.net_arch)
    hp["policy_kwargs"] = policy_kwargs
    updates = preset.updates[task]
    if algorithm in UNBIASED:
        hp["n_timesteps"] = updates * int(hp.get("n_samples", 200))
    else:
        if preset.learning_starts is not None:
            hp["learning_starts"] = preset.learning_starts
        # one update per env step once learning has started (train_freq 1, gradient_steps 1)
        hp["n_timesteps"] = int(hp["learning_starts"]) + updates
    hp["updates"] = updates
    return hp


def transitions_per_run(preset: Preset, algorithm: str, task: str) -> tuple[str, int]:
    """What a run learns from: ``("env", n)``, the env transitions one agent collects into its replay buffer
    (learning start included; each update samples a batch from them), or ``("model", n)``, the virtual
    transitions of UAD3/UDDPG/UTD3 (``n_samples`` fresh IID states per update, one model step from each)."""
    settings = run_settings(preset, algorithm, task)
    if algorithm in UNBIASED:
        return "model", int(settings["n_timesteps"])
    return "env", int(settings["n_timesteps"])
