"""The RL-Zoo layer: registration (not replacement), the Table 1 files in stock keys, RL-Zoo's own train and
enjoy, Optuna, and the launcher's one-line errors."""

from __future__ import annotations

import argparse
import ast
import inspect
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import pytest
import torch as th
import yaml

pytest.importorskip("rl_zoo3")

import rl_zoo3.callbacks
import rl_zoo3.exp_manager
import rl_zoo3.hyperparams_opt
import rl_zoo3.train
from rl_zoo3.exp_manager import ExperimentManager
from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
from rl_zoo3.utils import ALGOS

import sb3_ad3.zoo as zoo
from sb3_ad3 import AD3, UAD3, DecayingNormalActionNoise, NoiseDecayCallback
from sb3_ad3.common.utils import load_class
from sb3_ad3.envs import EVAL_MAX_EPISODE_STEPS, TRAIN_MAX_EPISODE_STEPS
from sb3_ad3.zoo import sizing
from sb3_ad3.zoo.samplers import CONVERTERS, SAMPLERS

th.set_num_threads(1)
ROOT = Path(__file__).resolve().parents[1]

# Table 1, written out again here (not read from the package): (initial variance, memory, Train_num)
TABLE_1 = {
    **{f"AD3/Maze{k}-v1": (10.0, 10_000, 800_000) for k in (1, 2, 3)},
    **{f"AD3/RobotArm{k}-v{v}": (1.0, 30_000, 800_000) for k in range(2, 8) for v in (0, 1)},
    "AD3/CartPoleContinuous-v0": (10.0, 50_000, 100_000),
    "AD3/AcrobotContinuous-v0": (10.0, 10_000, 800_000),
    "MountainCarContinuous-v0": (10.0, 10_000, 800_000),
    "Pendulum-v1": (10.0, 30_000, 800_000),
}
REPLAY_ALGOS = ("ad3", "td3", "ddpg")
ALL_FILES = (*REPLAY_ALGOS, "uad3", "uddpg", "utd3")
NOT_FROM_PAPER = (
    "net_arch",
    "weight_net_arch",
    "weight_init",
    "policy_delay",
    "target_policy_noise",
    "target_noise_clip",
    "sign_rule",
)
#: the keys of an entry RL-Zoo reads itself (beside the algorithm's constructor arguments)
RL_ZOO_KEYS = {
    "n_timesteps",
    "policy",
    "env_kwargs",
    "n_envs",
    "normalize",
    "callback",
    "noise_type",
    "noise_std",
    "frame_stack",
    "env_wrapper",
    "vec_env_wrapper",
    "monitor_kwargs",
}


def load_yaml(algo: str) -> dict[str, Any]:
    with open(zoo.hyperparams_path(algo)) as file:
        return yaml.safe_load(file)


def algorithm(algo: str) -> type:
    return ALGOS[algo]


def run_zoo(monkeypatch: pytest.MonkeyPatch, command_line: str) -> None:
    """``sb3-ad3-zoo COMMAND_LINE`` in this process (the launcher reads ``sys.argv``, as RL-Zoo does)."""
    monkeypatch.setattr(sys, "argv", ["sb3-ad3-zoo", *command_line.split()])
    zoo.main()


def zoo_error(monkeypatch: pytest.MonkeyPatch, command_line: str) -> str:
    with pytest.raises(SystemExit) as stop:
        run_zoo(monkeypatch, command_line)
    return str(stop.value.code)


# --- registration, not replacement ---------------------------------------------------------------


def test_registration_adds_to_rl_zoos_tables_and_replaces_nothing():
    assert {name: ALGOS[name] for name in zoo.PAPER_ALGOS} == zoo.PAPER_ALGOS
    assert all(HYPERPARAMS_SAMPLER[name] is SAMPLERS[name] for name in SAMPLERS)
    assert all(HYPERPARAMS_CONVERTER[name] is CONVERTERS[name] for name in CONVERTERS)
    assert (
        rl_zoo3.train.ExperimentManager is ExperimentManager and ExperimentManager.__module__ == "rl_zoo3.exp_manager"
    )
    assert rl_zoo3.exp_manager.TrialEvalCallback is rl_zoo3.callbacks.TrialEvalCallback
    for name in ("td3", "ddpg"):
        assert HYPERPARAMS_SAMPLER[name] is rl_zoo3.hyperparams_opt.sample_td3_params
        assert HYPERPARAMS_CONVERTER[name] is rl_zoo3.hyperparams_opt.convert_offpolicy_params
        assert (
            HYPERPARAMS_SAMPLER[name].__module__ == HYPERPARAMS_CONVERTER[name].__module__ == "rl_zoo3.hyperparams_opt"
        )
    zoo.register()  # idempotent
    assert ALGOS["ad3"] is AD3


def test_the_front_end_sets_nothing_of_rl_zoo_nor_sys():
    """No assignment to sys.argv, sys.modules or an attribute of an RL-Zoo module, no private RL-Zoo name."""
    for path in sorted((ROOT / "sb3_ad3" / "zoo").glob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
            for target in targets if isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)) else []:
                text = ast.unparse(target)
                assert not text.startswith(("sys.argv", "sys.modules", "rl_zoo3")), f"{path.name}: {text}"
            if isinstance(node, ast.Attribute) and ast.unparse(node).startswith("rl_zoo3"):
                private = node.attr.startswith("_") and not node.attr.endswith("__")
                assert not private, f"{path.name}: {ast.unparse(node)}"


# --- the hyperparameter files, in stock keys ------------------------------------------------------


@pytest.mark.parametrize("algo", ALL_FILES)
def test_every_key_is_one_stock_rl_zoo_reads(algo):
    """Each key is RL-Zoo's or the algorithm's constructor's; the noise is a callback entry whose keyword
    arguments NoiseDecayCallback takes (no key only a patched RL-Zoo would understand)."""
    parameters = set(inspect.signature(algorithm(algo)).parameters)
    for env_id, entry in load_yaml(algo).items():
        unknown = set(entry) - parameters - RL_ZOO_KEYS
        assert not unknown, (env_id, unknown)
        assert "noise_type" not in entry and "noise_std" not in entry, env_id
        ((path, kwargs),) = entry["callback"][0].items()
        assert load_class(path) is NoiseDecayCallback, env_id
        inspect.signature(NoiseDecayCallback).bind(**kwargs)


@pytest.mark.parametrize("algo", ALL_FILES)
def test_file_is_table_1(algo):
    entries = load_yaml(algo)
    assert set(entries) == set(TABLE_1) == set(EVAL_MAX_EPISODE_STEPS)
    for env_id, entry in entries.items():
        variance, memory, train_num = TABLE_1[env_id]
        noise = entry["callback"][0]["sb3_ad3.NoiseDecayCallback"]
        assert entry["learning_rate"] == 0.001 and entry["tau"] == 0.01 and entry["gamma"] == 0.9, env_id
        assert (noise["std"], noise["std_units"], noise["decay"]) == (variance, "action", 0.9995), env_id
        if algo in ("ad3", "uad3"):
            assert entry["weight_learning_rate"] == 0.001, env_id
            assert entry["policy_delay"] == 1 and entry["target_policy_noise"] == 0.0, env_id
            assert entry["policy_kwargs"]["weight_type"] == "state", env_id
        if algo in REPLAY_ALGOS:
            assert entry["buffer_size"] == entry["learning_starts"] == memory, env_id
            assert entry["n_timesteps"] == memory + train_num, env_id
            assert entry["batch_size"] == 200 and entry["train_freq"] == 1 and entry["gradient_steps"] == 1, env_id
            assert entry["env_kwargs"]["max_episode_steps"] == TRAIN_MAX_EPISODE_STEPS[env_id], env_id
        else:
            assert entry["n_samples"] == 200 and entry["n_timesteps"] == train_num * 200, env_id
            assert not {"buffer_size", "batch_size", "learning_starts"} & set(entry), env_id
        if algo in ("td3", "utd3"):
            assert (entry["policy_delay"], entry["target_policy_noise"], entry["target_noise_clip"]) == (2, 0.2, 0.5)


@pytest.mark.parametrize("algo", ALL_FILES)
def test_values_not_from_the_paper_are_marked(algo):
    for line in Path(zoo.hyperparams_path(algo)).read_text().splitlines():
        key = line.split(":")[0].strip()
        if key in NOT_FROM_PAPER:
            assert re.search(r"our choice|not from the paper", line), line
        if key == "std" and float(line.split(":")[1].split("#")[0]) >= 10.0:
            assert "Initial variance" in line


@pytest.mark.parametrize("algo", ALL_FILES)
def test_every_entry_builds_and_trains_in_rl_zoos_own_manager(tmp_path, algo):
    """Each entry through RL-Zoo's own ExperimentManager into a model that learns a few steps, its noise made by
    the entry's callback: Table 1's std in action units, decayed per update. Sizes are shrunk."""
    small = {"buffer_size": 64, "learning_starts": 16, "batch_size": 8} if algo in REPLAY_ALGOS else {"n_samples": 8}
    for env_id in load_yaml(algo):
        exp = ExperimentManager(
            argparse.Namespace(),
            algo,
            env_id,
            str(tmp_path),
            n_timesteps=32,
            eval_freq=-1,
            hyperparams=dict(small),
            config=zoo.hyperparams_path(algo),
            seed=0,
            verbose=0,
            log_interval=-1,  # rl_zoo3.train passes -1 (SB3's default)
        )
        model, _ = exp.setup_experiment()
        assert model.action_noise is None, env_id  # RL-Zoo builds no noise: the callback does
        exp.learn(model)
        assert model._n_updates > 0, env_id
        noise = model.action_noise
        assert isinstance(noise, DecayingNormalActionNoise), env_id
        half_range = (model.action_space.high - model.action_space.low) / 2
        assert np.allclose(noise._initial_sigma, TABLE_1[env_id][0] / half_range), env_id
        assert 0 <= model._n_updates - noise.num_updates <= 1, env_id  # the last update is counted at the next step


# --- RL-Zoo's own train and enjoy -----------------------------------------------------------------


def test_stock_rl_zoo_train_reads_our_files(tmp_path):
    """The front door alone: RL-Zoo's train() after the import trains ad3 from our file; stock RL-Zoo (its
    own module, envs from --gym-packages) trains td3 from ours."""
    common = ["-n", "300", "-params", "learning_starts:100", "--eval-freq", "-1", "--seed", "0", "--num-threads", "1"]
    ad3 = [
        sys.executable,
        "-c",
        "import sb3_ad3.zoo; from rl_zoo3.train import train; train()",
        "--algo",
        "ad3",
        "--env",
        "AD3/Maze1-v1",
        "-conf",
        zoo.hyperparams_path("ad3"),
        "-f",
        str(tmp_path),
        *common,
    ]
    td3 = [
        sys.executable,
        "-m",
        "rl_zoo3.train",
        "--gym-packages",
        "sb3_ad3",
        "--algo",
        "td3",
        "--env",
        "AD3/Maze1-v1",
        "-conf",
        zoo.hyperparams_path("td3"),
        "-f",
        str(tmp_path),
        *common,
    ]
    for command in (ad3, td3):
        done = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path)
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    model = AD3.load(tmp_path / "ad3" / "AD3-Maze1-v1_1" / "AD3-Maze1-v1.zip")
    assert model._n_updates == 200 and model.learning_starts == 100
    assert np.allclose(model.action_noise.sigma, 10.0 * 0.9995**200) and np.allclose(model.action_noise._min_sigma, 0.3)
    from stable_baselines3 import TD3

    td3_model = TD3.load(tmp_path / "td3" / "AD3-Maze1-v1_1" / "AD3-Maze1-v1.zip")
    assert isinstance(td3_model.action_noise, DecayingNormalActionNoise)
    assert np.allclose(td3_model.action_noise.sigma, 10.0 * 0.9995**199)  # decayed before each step


@pytest.fixture(scope="module")
def ad3_run(tmp_path_factory):
    """A short AD3 run on Pendulum-v1 through sb3-ad3-zoo, its output kept."""
    logs = tmp_path_factory.mktemp("logs")
    with pytest.MonkeyPatch.context() as patch:
        import contextlib
        import io

        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            run_zoo(
                patch,
                f"train --algo ad3 --env Pendulum-v1 -conf {zoo.hyperparams_path('ad3')} -n 600 -params "
                f"learning_starts:100 buffer_size:600 --eval-freq 300 --eval-episodes 2 --seed 0 -f {logs}",
            )
    (logs / "stdout.txt").write_text(out.getvalue())
    return logs


def test_train_prints_the_size_and_the_papers_protocol_first(ad3_run):
    out = (ad3_run / "stdout.txt").read_text()
    assert out.startswith(
        "Run size: 600 timesteps = 100 steps filling the replay memory (learning_starts) + 500 steps with 500 updates; "
        "training episodes of at most 200 steps; 2 evaluation(s) x 2 episodes of at most 200 steps (up to 800 "
        "evaluation steps)\nThe paper's evaluation protocol: --eval-freq 500 --eval-episodes 100 --eval-env-kwargs "
        "max_episode_steps:100\nA short run: no duration estimate\n"
    ), out[:1000]
    run = ad3_run / "ad3" / "Pendulum-v1_1"
    assert list(np.load(run / "evaluations.npz")["timesteps"]) == [300, 600]
    assert AD3.load(run / "Pendulum-v1.zip")._n_updates == 500


def test_the_estimate_of_a_longer_run(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sizing, "SHORT_RUN_UPDATES", 10)
    run_zoo(
        monkeypatch,
        f"train --algo uad3 --env AD3/Maze1-v1 -conf {zoo.hyperparams_path('uad3')} -n 2000 "
        f"-params n_samples:100 --eval-freq 10 --eval-episodes 2 --seed 0 -f {tmp_path}",
    )
    out = capsys.readouterr().out
    assert "Run size: 2,000 timesteps = 20 iterations of 100 virtual agents, one update each; 2 evaluation(s)" in out
    assert re.search(
        r"Estimated duration: about \d+ s: training \d+ s, evaluation at most \d+ s \(\d+\.\d\d ms per "
        r"iteration\), here with 1 torch thread\(s\), from a timed probe",
        out,
    ), out
    assert out.index("Estimated duration") < out.index("Eval num_timesteps")
    assert UAD3.load(tmp_path / "uad3" / "AD3-Maze1-v1_1" / "AD3-Maze1-v1.zip")._n_updates == 20


def test_paper_protocol_flags_give_the_papers_evaluations(tmp_path, monkeypatch):
    """The printed flags: every 500 updates (UAD3: iterations), 100 episodes of at most Runout steps."""
    run_zoo(
        monkeypatch,
        f"train --algo uad3 --env AD3/Maze1-v1 -conf {zoo.hyperparams_path('uad3')} -n 10000 "
        "-params n_samples:10 --eval-freq 500 --eval-episodes 100 --eval-env-kwargs "
        f"max_episode_steps:100 --seed 0 -f {tmp_path}",
    )
    evaluations = np.load(tmp_path / "uad3" / "AD3-Maze1-v1_1" / "evaluations.npz")
    assert list(evaluations["timesteps"]) == [5000, 10000] and evaluations["results"].shape == (2, 100)
    assert (evaluations["ep_lengths"] <= EVAL_MAX_EPISODE_STEPS["AD3/Maze1-v1"]).all()


def test_enjoy_and_plots(ad3_run, monkeypatch, capsys):
    run_zoo(monkeypatch, f"enjoy --algo ad3 --env Pendulum-v1 -f {ad3_run} --no-render -n 250")
    assert "Episode Reward" in capsys.readouterr().out
    run_zoo(monkeypatch, f"all_plots -a ad3 -e Pendulum-v1 -f {ad3_run} --no-display -o {ad3_run}/plot")
    assert (ad3_run / "plot.pkl").is_file()


def test_enjoy_after_optimize_and_without_a_model(ad3_run, monkeypatch, capsys):
    """-optimize leaves no model-less run folder behind; one made otherwise is named with the run to load."""
    run_zoo(
        monkeypatch,
        f"train --algo ad3 --env Pendulum-v1 -conf {zoo.hyperparams_path('ad3')} -n 150 -optimize "
        "--n-trials 1 --no-optim-plots --eval-episodes 1 -params learning_starts:100 buffer_size:150 "
        f"-f {ad3_run}",
    )
    assert sorted(path.name for path in (ad3_run / "ad3").iterdir() if path.is_dir()) == ["Pendulum-v1_1"]
    assert "Removed " in capsys.readouterr().out
    run_zoo(monkeypatch, f"enjoy --algo ad3 --env Pendulum-v1 -f {ad3_run} --no-render -n 50")
    (ad3_run / "ad3" / "Pendulum-v1_2").mkdir()
    try:
        message = zoo_error(monkeypatch, f"enjoy --algo ad3 --env Pendulum-v1 -f {ad3_run} --no-render")
    finally:
        (ad3_run / "ad3" / "Pendulum-v1_2").rmdir()
    assert message == (
        f"sb3-ad3-zoo enjoy: error: {ad3_run}/ad3/Pendulum-v1_2 holds no model to load; the newest run with one is "
        "Pendulum-v1_1: pass --exp-id 1"
    )


def test_ctrl_c_saves_the_model_and_i_continues_the_run(tmp_path, monkeypatch, capsys):
    """RL-Zoo's own: Ctrl-C saves the model (and with --save-replay-buffer its memory); -i continues it, the
    noise's decay from its count of updates."""
    original = AD3.train

    def train(self, *args, **kwargs):
        original(self, *args, **kwargs)
        if self._n_updates == 50:
            raise KeyboardInterrupt

    monkeypatch.setattr(AD3, "train", train)
    common = f"--algo ad3 --env Pendulum-v1 -conf {zoo.hyperparams_path('ad3')} --eval-freq -1 --save-replay-buffer"
    run_zoo(monkeypatch, f"train {common} -n 300 -params learning_starts:100 -f {tmp_path}")
    first = tmp_path / "ad3" / "Pendulum-v1_1"
    assert AD3.load(first / "Pendulum-v1.zip")._n_updates == 50 and (first / "replay_buffer.pkl").is_file()
    monkeypatch.setattr(AD3, "train", original)
    run_zoo(
        monkeypatch, f"train {common} -n 100 -params learning_starts:0 -i {first / 'Pendulum-v1.zip'} -f {tmp_path}"
    )
    model = AD3.load(tmp_path / "ad3" / "Pendulum-v1_2" / "Pendulum-v1.zip")
    assert model._n_updates == 150 and model.action_noise.num_updates in (149, 150)
    assert np.allclose(model.action_noise._initial_sigma, 5.0)  # the resumed noise, not a fresh one


# --- one-line errors and the version ---------------------------------------------------------------


@pytest.mark.parametrize(
    ("command_line", "message"),
    [
        (
            "train --algo ad3 --env Pendulm-v1",
            "train: error: --env Pendulm-v1 is not a registered environment; did you mean Pendulum-v1?",
        ),
        (
            "enjoy --algo ad3 --env Pendulm-v1",
            "enjoy: error: --env Pendulm-v1 is not a registered environment; did you mean Pendulum-v1?",
        ),
        (
            "train --algo ad3 --env Pendulum-v1 -params learning_starts=1000",
            "train: error: -params learning_starts=1000: an entry is key:value; did you mean learning_starts:1000?",
        ),
        (
            "train --algo ad3 --env Pendulum-v1 -params learning_starts:1o00",
            "train: error: -params "
            "learning_starts:1o00: '1o00' is not a Python value (SyntaxError); did you mean learning_starts:1000?",
        ),
        (
            "train --algo td3 --env Pendulum-v1 -params learning_startz:500",
            "train: error: -params learning_startz: "
            "TD3 has no hyperparameter 'learning_startz'; did you mean learning_starts?",
        ),
        (
            "train --algo uad3 --env AD3/Maze1-v1 -conf CONF -optimize",
            "train: error: -optimize with uad3: RL-Zoo "
            "counts --n-evaluations in callback calls, one per iteration of n_samples=200 timesteps here; pass "
            "--n-evaluations 200 (one evaluation a trial) or k x 200",
        ),
        (
            "enjoy --algo td3 --env Pendulum-v1 -f LOGS",
            "enjoy: error: no run of td3 on Pendulum-v1 with a model in "
            "LOGS/td3/ (RL-Zoo's own agents: python -m rl_zoo3.load_from_hub)",
        ),
    ],
)
def test_mistakes_are_one_line_errors(monkeypatch, tmp_path, command_line, message):
    command_line = command_line.replace("CONF", zoo.hyperparams_path("uad3")).replace("LOGS", str(tmp_path))
    message = message.replace("LOGS", str(tmp_path))
    assert zoo_error(monkeypatch, command_line) == f"sb3-ad3-zoo {message}"
    assert not (tmp_path / "td3").exists()


def test_a_missing_conf_file_names_ours(monkeypatch):
    assert zoo_error(monkeypatch, "train --algo ad3 --env Pendulum-v1") == (
        f"sb3-ad3-zoo train: error: --algo ad3 needs --conf-file: RL-Zoo has no ad3.yml; Table 1's is -conf "
        f"{zoo.hyperparams_path('ad3')}"
    )
    assert "RL-Zoo has only a 'default' entry for it" in zoo_error(monkeypatch, "train --algo td3 --env AD3/Maze1-v1")


def test_version_names_the_libraries(monkeypatch, capsys):
    from importlib import metadata

    import stable_baselines3

    for command_line in ("--version", "train --version"):
        run_zoo(monkeypatch, command_line)
        assert capsys.readouterr().out.strip() == (
            f"sb3-ad3 {metadata.version('sb3-ad3')} (stable-baselines3 {stable_baselines3.__version__}, torch "
            f"{metadata.version('torch')}, rl_zoo3 {metadata.version('rl_zoo3')})"
        )


def test_help_is_the_manual(monkeypatch, capsys):
    run_zoo(monkeypatch, "--help")
    out = capsys.readouterr().out
    assert "import sb3_ad3.zoo; from rl_zoo3.train import train; train()" in out and "docs/zoo.md" in out


# --- Optuna ----------------------------------------------------------------------------------------


def test_samplers_match_converters():
    """A trial reloaded with --trial-id builds what was tuned: the converter's callback entry is the sampler's
    noise (scaled units, the trial's decay, no floor)."""
    for algo, sampler in SAMPLERS.items():
        params = {
            "learning_rate": 1e-3,
            "tau": 0.01,
            "one_minus_gamma": 0.1,
            "net_arch": "big",
            "noise_std": 5.0,
            "noise_decay": 0.9995,
        }
        if algo in ("ad3", "uad3"):
            params.update(weight_learning_rate=1e-3, weight_net_arch="small", weight_type="state", weight_squash="clip")
        if algo == "ad3":
            params["batch_size"] = 200
        sampled = sampler(optuna.trial.FixedTrial(params), 2, 1, {})
        converted = CONVERTERS[algo](params)
        noise = sampled.pop("action_noise")
        ((_, kwargs),) = converted.pop("callback")[0].items()
        made = NoiseDecayCallback(**kwargs).make_noise(__import__("gymnasium").spaces.Box(-2, 2, (2,)))
        assert np.allclose(noise.sigma, made.sigma) and noise._decay == made._decay == 0.9995
        assert converted == sampled, algo
        assert math.isclose(sampled["gamma"], 0.9) and sampled["policy_kwargs"]["net_arch"] == [400, 300]


def test_optimize_journal_and_reload(tmp_path, monkeypatch, capsys):
    storage = tmp_path / "study.log"
    common = (
        f"--algo ad3 --env Pendulum-v1 -conf {zoo.hyperparams_path('ad3')} -params learning_starts:50 buffer_size:200"
    )
    run_zoo(
        monkeypatch,
        f"train {common} -n 150 -optimize --n-trials 2 --n-jobs 2 --no-optim-plots --eval-episodes 1 "
        f"--storage {storage} --study-name s -f {tmp_path}",
    )
    study = optuna.load_study(
        storage=optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(storage))), study_name="s"
    )
    complete = study.get_trials(states=[optuna.trial.TrialState.COMPLETE])
    assert len(complete) == 2 and all(np.isfinite(trial.value) for trial in complete)
    out = capsys.readouterr().out
    for trial in complete:
        assert f"Trial {trial.number}: exploration noise decaying-normal, std {trial.params['noise_std']:.3g}" in out
    best = next(trial for trial in complete if trial.number == 1)  # RL-Zoo loads no trial 0 (refused below)
    run_zoo(
        monkeypatch,
        f"train {common} -n 60 --storage {storage} --study-name s --trial-id {best.number} "
        f"--eval-freq -1 -f {tmp_path / 'reload'}",
    )
    model = AD3.load(tmp_path / "reload" / "ad3" / "Pendulum-v1_1" / "Pendulum-v1.zip")
    assert (
        math.isclose(model.gamma, 1 - best.params["one_minus_gamma"]) and model.batch_size == best.params["batch_size"]
    )
    assert np.allclose(model.action_noise._initial_sigma, best.params["noise_std"])  # scaled units
    assert model.action_noise._decay == best.params["noise_decay"] and np.allclose(model.action_noise._min_sigma, 0)
    message = zoo_error(monkeypatch, f"train {common} --storage {storage} --study-name s --trial-id 0")
    assert message.startswith("sb3-ad3-zoo train: error: --trial-id 0: RL-Zoo reads 0 as no trial")


# --- HER ---------------------------------------------------------------------------------------------


def test_ad3_learns_with_her():
    """AD3 with SB3's HerReplayBuffer and MultiInputPolicy on a goal-conditioned env (docs/zoo.md)."""
    from stable_baselines3 import HerReplayBuffer
    from stable_baselines3.common.envs import BitFlippingEnv

    env = BitFlippingEnv(n_bits=4, continuous=True, max_steps=4)
    model = AD3(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        learning_starts=50,
        batch_size=32,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        seed=0,
    )
    model.learn(300)
    assert model._n_updates > 0 and isinstance(model.replay_buffer, HerReplayBuffer)
    assert model.predict(env.reset()[0], deterministic=True)[0].shape == (4,)
