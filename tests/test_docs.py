"""The API reference (``docs/``) builds with Sphinx, warnings as errors, as the README says to build it, and
documents what it should: the algorithms' constructor parameters and SB3's methods they inherit, the
guides, and no Markdown link left pointing at a ``.md`` file."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("sphinx") is None,
    reason='Sphinx is not installed (pip install -c constraints.txt -e ".[docs]"; the tests extra has it)',
)

GUIDES = ("readme", "algorithms", "defaults", "environments", "zoo", "checkpoints", "speed", "benchmarks")
API_PAGES = ("algorithms", "policies", "envs", "callbacks", "hyperparams", "precision")
ALGORITHM_PAGES = ("ad3", "uad3", "uddpg", "utd3")


@pytest.fixture(scope="module")
def html(tmp_path_factory) -> Path:
    """The HTML build of docs/, made once for the module (about ten seconds)."""
    out = tmp_path_factory.mktemp("docs") / "html"
    build = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-j", "1", "-b", "html", "docs", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert build.returncode == 0, f"the docs build failed:\n{build.stdout}\n{build.stderr}"
    assert "WARNING" not in build.stderr and "ERROR" not in build.stderr, build.stderr
    return out


@pytest.mark.timeout(300)
def test_every_page_is_built(html):
    missing = [
        page
        for page in (
            *GUIDES,
            *(f"api/{name}" for name in API_PAGES),
            *(f"modules/{name}" for name in ALGORITHM_PAGES),
            "index",
        )
        if not (html / f"{page}.html").is_file()
    ]
    assert not missing, f"pages not built: {missing}"


@pytest.mark.timeout(300)
def test_the_ad3_page_documents_its_constructor_and_sb3s_methods(html):
    for name in ("AD3", "UAD3", "UDDPG", "UTD3"):
        assert f'id="sb3_ad3.{name}"' in (html / "modules" / f"{name.lower()}.html").read_text(encoding="utf-8"), name
    page = (html / "modules" / "ad3.html").read_text(encoding="utf-8")
    # AD3's own keyword-only parameters, from its docstring
    for parameter in ("weight_learning_rate", "sign_rule", "precision"):
        assert f"<strong>{parameter}</strong>" in page, parameter
    # what AD3 inherits from Stable-Baselines3
    for method in ("learn", "predict", "save", "load", "set_env"):
        assert f'id="sb3_ad3.AD3.{method}"' in page, method


@pytest.mark.timeout(300)
def test_the_api_pages_document_the_policies_envs_and_callbacks(html):
    expected = {
        "policies": (
            "sb3_ad3.ad3.policies.AD3Policy",
            "sb3_ad3.ad3.policies.MlpPolicy",
            "sb3_ad3.ad3.policies.WeightNetwork",
        ),
        "envs": (
            "sb3_ad3.envs.RobotArmEnv",
            "sb3_ad3.envs.ContinuousMazeEnv",
            "sb3_ad3.envs.CartPoleContinuousEnv",
            "sb3_ad3.envs.AcrobotContinuousEnv",
            "sb3_ad3.envs.RobotArmModel",
            "sb3_ad3.envs.BatchedModel",
            "sb3_ad3.envs.KernelModel",
            "sb3_ad3.envs.get_batched_model",
            "sb3_ad3.envs.register_batched_model",
            "sb3_ad3.envs.make_train_env",
            "sb3_ad3.envs.make_eval_env",
            "sb3_ad3.envs.maze_optimum",
        ),
        "callbacks": (
            "sb3_ad3.common.callbacks.OverestimationCallback",
            "sb3_ad3.common.callbacks.ParallelEvalCallback",
            "sb3_ad3.NoiseDecayCallback",
            "sb3_ad3.DecayingNormalActionNoise",
        ),
        "hyperparams": ("sb3_ad3.paper_hyperparams",),
        "precision": ("sb3_ad3.common.precision.fast_fp32_matmul", "sb3_ad3.common.precision.autocast"),
    }
    for name, objects in expected.items():
        page = (html / "api" / f"{name}.html").read_text(encoding="utf-8")
        missing = [obj for obj in objects if f'id="{obj}"' not in page]
        assert not missing, f"api/{name}.html lacks {missing}"


@pytest.mark.timeout(300)
def test_markdown_links_became_pages_or_repository_links(html):
    """A link of a guide to another Markdown file goes to its page (or, outside docs/, to the repository)."""
    stray = {}
    for page in html.rglob("*.html"):
        links = re.findall(r'href="([^"#:]+\.md)(?:#[^"]*)?"', page.read_text(encoding="utf-8"))
        if links:
            stray[str(page.relative_to(html))] = links
    assert not stray, f"links to .md files in the HTML: {stray}"
    guide = (html / "zoo.html").read_text(encoding="utf-8")
    assert 'href="algorithms.html#the-sign-rule-sign-rule-text-default-or-proof"' in guide


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", ALGORITHM_PAGES)
def test_each_algorithm_has_an_sb3_style_page(html, name):
    """Stable-Baselines3's and sb3-contrib's shape: what it can be used with (spaces, multiprocessing), an
    example, its results with numbers, how to replicate them, comments (departures from the paper), the
    parameters; listed in the index's table of contents."""
    page = (html / "modules" / f"{name}.html").read_text(encoding="utf-8")
    for section in ("Can I use?", "Example", "Results", "How to replicate", "Comments", "Parameters"):
        assert f">{section}<" in page, (name, section)
    assert "sign-flip test over tasks" in page and "not on this page yet" not in page
    assert "Multi processing" in page and "Observation" in page
    assert "https://github.com/sb3-ad3/sb3-ad3/blob/main/benchmarks/README.md" in page
    assert "<strong>n_samples</strong>" in page or name == "ad3"
    assert f'href="modules/{name}.html"' in (html / "index.html").read_text(encoding="utf-8")


@pytest.mark.timeout(300)
def test_every_anchor_of_the_site_exists(html):
    """Every ``page.html#id`` link of the built site (the highlighted sources' ``[docs]`` links included) names
    an id of that page."""
    ids: dict[Path, set[str]] = {}
    broken = []
    for page in html.rglob("*.html"):
        for target, anchor in re.findall(r'href="([^"#:]*\.html)?#([^"]+)"', page.read_text(encoding="utf-8")):
            path = (page.parent / target).resolve() if target else page
            if path not in ids:
                text = path.read_text(encoding="utf-8") if path.is_file() else ""
                ids[path] = set(re.findall(r'id="([^"]+)"', text))
            if anchor not in ids[path]:
                broken.append(f"{page.relative_to(html)}: {target}#{anchor}")
    assert not broken, "\n".join(broken)
