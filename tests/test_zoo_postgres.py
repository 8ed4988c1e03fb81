"""Distributed tuning: two worker processes share one Optuna study in a PostgreSQL RDB storage.

Needs a PostgreSQL server: ``.ci/start-postgres`` starts one on 127.0.0.1:5432 with the credentials
below (CI runs it before the tests); ``SB3_AD3_POSTGRES_URL`` points the test at another server.
The test is skipped, saying why, only when no server can be reached.
"""

from __future__ import annotations

import os
import subprocess
import sys
import uuid
from pathlib import Path

import pytest
import yaml

optuna = pytest.importorskip("optuna")
pytest.importorskip("rl_zoo3")

DEFAULT_URL = "postgresql+psycopg2://sb3_ad3:sb3_ad3@127.0.0.1:5432/sb3_ad3_optuna"
URL = os.environ.get("SB3_AD3_POSTGRES_URL", DEFAULT_URL)
ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "hyperparams" / "ad3.yml"


def _reachable(url: str) -> str | None:
    """None if the server answers, else why not."""
    try:
        import sqlalchemy
    except ImportError as error:
        return f"sqlalchemy is not installed ({error})"
    try:
        import psycopg2  # noqa: F401
    except ImportError as error:
        return f"psycopg2 is not installed (pip install psycopg2-binary): {error}"
    try:
        engine = sqlalchemy.create_engine(url, connect_args={"connect_timeout": 3})
        with engine.connect() as connection:
            connection.execute(sqlalchemy.text("select 1"))
        engine.dispose()
    except Exception as error:  # any failure to connect means: no server for this test
        return f"no PostgreSQL server at {url} (run .ci/start-postgres): {type(error).__name__}: {error}"
    return None


def _zoo(*argv: object, log: Path) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    command = [sys.executable, "-m", "sb3_ad3.zoo", *map(str, argv)]
    return subprocess.Popen(command, cwd=ROOT, env=env, stdout=log.open("w"), stderr=subprocess.STDOUT)


def test_two_workers_share_a_postgres_study(tmp_path):
    reason = _reachable(URL)
    if reason is not None:
        pytest.skip(reason)
    study_name = f"sb3-ad3-test-{uuid.uuid4().hex[:8]}"
    # Create the study once before starting workers (as docs/zoo.md says): workers then load it
    optuna.create_study(storage=URL, study_name=study_name, direction="maximize")
    try:
        common = [
            "train",
            "--algo",
            "ad3",
            "--env",
            "Pendulum-v1",
            "-conf",
            CONF,
            "-n",
            300,
            "-optimize",
            "--n-trials",
            2,
            "--storage",
            URL,
            "--study-name",
            study_name,
            "--no-optim-plots",
            "--num-threads",
            1,
            "--eval-episodes",
            1,
            "-params",
            "learning_starts:100",
            "buffer_size:300",
        ]
        workers = [
            _zoo(*common, "--seed", seed, "-f", tmp_path / f"worker{seed}", log=tmp_path / f"worker{seed}.txt")
            for seed in (1, 2)
        ]
        for seed, worker in zip((1, 2), workers, strict=True):
            assert worker.wait(timeout=240) == 0, (tmp_path / f"worker{seed}.txt").read_text()[-3000:]

        study = optuna.load_study(storage=URL, study_name=study_name)
        complete = study.get_trials(states=[optuna.trial.TrialState.COMPLETE])
        assert len(complete) == 4

        # RL-Zoo reads --trial-id 0 as no trial (the launcher refuses it in one line): reload the best of the others
        best = max((trial for trial in complete if trial.number > 0), key=lambda trial: trial.value)
        log = tmp_path / "reload.txt"
        reload = _zoo(
            "train",
            "--algo",
            "ad3",
            "--env",
            "Pendulum-v1",
            "-conf",
            CONF,
            "-n",
            150,
            "--storage",
            URL,
            "--study-name",
            study_name,
            "--trial-id",
            best.number,
            "--eval-freq",
            -1,
            "-params",
            "learning_starts:100",
            "buffer_size:300",
            "--num-threads",
            1,
            "-f",
            tmp_path / "reload",
            log=log,
        )
        assert reload.wait(timeout=120) == 0, log.read_text()[-3000:]
        with open(tmp_path / "reload" / "ad3" / "Pendulum-v1_1" / "Pendulum-v1" / "config.yml") as file:
            config = dict(yaml.load(file, Loader=yaml.UnsafeLoader))
        for key in ("learning_rate", "weight_learning_rate", "tau", "batch_size"):
            assert config[key] == best.params[key], key
        noise = config["callback"][0]["sb3_ad3.NoiseDecayCallback"]  # the trial's noise, as an entry's callback
        assert (noise["std"], noise["decay"]) == (best.params["noise_std"], best.params["noise_decay"])
        assert config["gamma"] == pytest.approx(1 - best.params["one_minus_gamma"])
        assert config["policy_kwargs"]["weight_squash"] == best.params["weight_squash"]
    finally:
        optuna.delete_study(study_name=study_name, storage=URL)
