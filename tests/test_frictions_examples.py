"""The examples of the algorithms' pages (``docs/modules/*.rst``) run as printed, their budgets shrunk."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

PAGES = sorted((Path(__file__).resolve().parent.parent / "docs" / "modules").glob("*.rst"))


def python_blocks(page: Path) -> list[str]:
    """The ``.. code-block:: python`` blocks of an RST page, dedented."""
    blocks, lines = [], page.read_text(encoding="utf-8").splitlines()
    for number, line in enumerate(lines):
        if line.strip() != ".. code-block:: python":
            continue
        body = []
        for following in lines[number + 1 :]:
            if following.strip() and not following.startswith(" "):
                break
            body.append(following)
        indent = min(len(item) - len(item.lstrip()) for item in body if item.strip())
        blocks.append("\n".join(item[indent:] for item in body))
    return blocks


def test_every_algorithm_page_has_an_example():
    assert [page.stem for page in PAGES] == ["ad3", "uad3", "uddpg", "utd3"]
    assert all(python_blocks(page) for page in PAGES)


@pytest.mark.timeout(300)
@pytest.mark.parametrize("page", PAGES, ids=[page.stem for page in PAGES])
def test_the_example_runs(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for block in python_blocks(page):
        code, count = re.subn(r"total_timesteps=[\d_ *]+", "total_timesteps=400", block)
        assert count, "the example trains"
        code = code.replace("verbose=1", "verbose=0")
        exec(compile(code, f"{page.name} example", "exec"), {"__name__": "example"})
    assert list(tmp_path.glob("*.zip")), "the example saves its model"
