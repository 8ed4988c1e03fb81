"""Every module that ``sb3_ad3`` imports when it is imported is covered by the base dependencies of
``pyproject.toml`` (or by what they depend on), so that the documented base install runs the README's Python
example; imports made inside functions (optional features such as rendering) are covered by an extra at least.
``sb3_ad3.zoo`` is the RL-Zoo front end and needs the ``zoo`` extra: it is not part of the base."""

import ast
import importlib.metadata as metadata
import re
import sys
import tomllib
from pathlib import Path

import sb3_ad3

PACKAGE = Path(sb3_ad3.__file__).resolve().parent


def _name(requirement: str) -> str:
    return re.split(r"[\s<>=!~;\[(@]", requirement.strip(), maxsplit=1)[0].lower().replace("_", "-")


def _closure(names: set[str]) -> set[str]:
    """``names`` and every distribution they require (their base requirements, recursively), installed ones."""
    seen: set[str] = set()
    todo = list(names)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        try:
            requirements = metadata.requires(name) or []
        except metadata.PackageNotFoundError:
            continue
        todo += [_name(r) for r in requirements if "extra ==" not in r]
    return seen


def _pyproject() -> dict:
    return tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())


def _imports(path: Path) -> tuple[set[str], set[str]]:
    """Top-level module names imported at module level, and inside functions, by one file (relative imports and
    ``if TYPE_CHECKING:`` blocks left out)."""
    tree = ast.parse(path.read_text())
    module_level: set[str] = set()
    lazy: set[str] = set()

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                continue
            inside = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                (lazy if inside else module_level).update(alias.name.split(".")[0] for alias in child.names)
            elif isinstance(child, ast.ImportFrom) and child.level == 0 and child.module:
                (lazy if inside else module_level).add(child.module.split(".")[0])
            visit(child, inside)

    visit(tree, False)
    return module_level, lazy


def test_the_base_install_covers_what_sb3_ad3_imports():
    project = _pyproject()["project"]
    base = _closure({_name(r) for r in project["dependencies"]})
    extras = base | _closure({_name(r) for reqs in project["optional-dependencies"].values() for r in reqs})
    distributions = metadata.packages_distributions()
    missing, missing_lazy = [], []
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE)
        if relative.parts[0] == "zoo":
            continue
        module_level, lazy = _imports(path)
        for names, covered, out in ((module_level, base, missing), (lazy, extras, missing_lazy)):
            for name in sorted(names - set(sys.stdlib_module_names) - {"sb3_ad3", "__future__"}):
                owners = {d.lower().replace("_", "-") for d in distributions.get(name, [name])}
                if not owners & covered:
                    out.append(f"{relative}: {name} ({', '.join(sorted(owners))})")
    assert not missing, f"imported at module level but not in the base dependencies: {missing}"
    assert not missing_lazy, f"imported inside functions but in no dependency or extra: {missing_lazy}"


def test_the_check_sees_a_missing_dependency():
    """The closure of the base is what it should be: PyYAML is in it (``paper_hyperparams`` needs it), rl_zoo3 is
    not (the ``zoo`` extra)."""
    base = _closure({_name(r) for r in _pyproject()["project"]["dependencies"]})
    assert "pyyaml" in base and "stable-baselines3" in base
    assert "rl-zoo3" not in base and "optuna" not in base


def _release(version: str) -> tuple[int, ...]:
    return tuple(int(part) for part in re.findall(r"\d+", version.split("+")[0])[:3])


def test_the_floors_are_the_versions_installed():
    """pyproject claims what CI runs: each base dependency's floor is the release line installed here (as CI
    installs it), and so is Python's. A newer release installed means the floor should rise with it."""
    project = _pyproject()["project"]
    python_floor = _release(project["requires-python"])
    assert python_floor == sys.version_info[:2], f"requires-python {project['requires-python']}, running {sys.version}"
    for requirement in project["dependencies"]:
        floor = re.search(r">=\s*([\w.]+)", requirement)
        assert floor, f"{requirement} has no floor"
        wanted, installed = _release(floor[1]), _release(metadata.version(_name(requirement)))
        assert installed[: len(wanted)] >= wanted, f"{requirement}: {installed} installed, below the floor"
        assert installed[:2] == wanted[:2], f"{requirement}: CI runs {installed}, raise the floor to what it runs"
