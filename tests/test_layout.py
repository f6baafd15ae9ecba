"""The layout a reader can hold: no module of the library or the problem scripts is over about
800 lines (as ``ruff format`` writes them), and no module imports a core dependency inside a
function (only the optional extras are imported where they are used)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODULES = sorted(
    [*ROOT.joinpath("wingopt").rglob("*.py"), *ROOT.joinpath("problems").rglob("*.py")]
)
MAX_LINES = 820

#: imported where they are used: the optional extras of pyproject.toml, and the standard
#: library's version-dependent tomllib
LAZY = {"panel", "bokeh", "dask", "distributed", "pandas", "playwright", "tomllib", "tomli"}


def _rel(path):
    return str(path.relative_to(ROOT))


@pytest.mark.parametrize("path", MODULES, ids=_rel)
def test_module_is_not_over_about_800_lines(path):
    n = len(path.read_text().splitlines())
    assert n <= MAX_LINES, f"{_rel(path)} has {n} lines: split it by concept"


def _local_imports(tree):
    for fn in ast.walk(tree):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Import):
                yield from ((a.name, node.lineno) for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                yield ("." * node.level + (node.module or ""), node.lineno)


@pytest.mark.parametrize("path", MODULES, ids=_rel)
def test_no_function_local_import_of_a_core_dependency(path):
    tree = ast.parse(path.read_text())
    bad = [
        f"{name} (line {line})"
        for name, line in _local_imports(tree)
        if name.lstrip(".").split(".")[0] not in LAZY
        and not name.startswith(".page")
        and not name.startswith("wingopt.design.page")
    ]
    assert not bad, f"{_rel(path)} imports inside a function: {', '.join(bad)}"
