"""A new user's first steps with the front ends: ``--version`` names the libraries, the help names the published
guide, the guides the zoo prints exist, and HER with AD3 is documented where the zoo is."""

from __future__ import annotations

from pathlib import Path

import pytest

from sb3_ad3 import __version__
from sb3_ad3.__main__ import DOCS_URL, versions
from sb3_ad3.__main__ import main as main_job

ROOT = Path(__file__).resolve().parent.parent


def test_main_job_version_names_the_libraries(capsys):
    with pytest.raises(SystemExit) as stop:
        main_job(["--version"])
    assert stop.value.code == 0
    out = capsys.readouterr().out.strip()
    assert out == versions() and out.startswith(f"sb3-ad3 {__version__} (stable-baselines3 ")
    assert ", torch " in out and ", rl_zoo3 " in out


def test_main_job_help_names_the_published_docs(capsys):
    with pytest.raises(SystemExit):
        main_job(["--help"])
    assert f"Documentation: {DOCS_URL}" in capsys.readouterr().out


def test_the_zoo_guide_exists_and_documents_her():
    assert DOCS_URL == "https://github.com/sb3-ad3/sb3-ad3/blob/main/docs"
    guide = (ROOT / "docs" / "zoo.md").read_text()
    assert "HerReplayBuffer" in guide and "MultiInputPolicy" in guide
    pytest.importorskip("rl_zoo3")
    import sb3_ad3.zoo

    assert f"{DOCS_URL}/zoo.md" in (sb3_ad3.zoo.__doc__ or "")
