"""Every module's public names import: ``from m import *`` works for each module of wingopt."""

import importlib
import pkgutil

import pytest

import wingopt

#: the extras of pyproject.toml (design, batch): a module that needs one is skipped when it is absent
OPTIONAL = {"panel", "bokeh", "dask", "distributed", "pandas"}


def modules() -> list:
    names = [info.name for info in pkgutil.walk_packages(wingopt.__path__, "wingopt.")]
    return ["wingopt"] + sorted(n for n in names if not n.endswith("__main__"))


@pytest.mark.parametrize("name", modules())
def test_star_import(name):
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] in OPTIONAL:
            pytest.skip(f"{name} needs the optional {exc.name}")
        raise
    names = getattr(module, "__all__", None)
    assert names is not None, f"{name} has no __all__"
    assert len(set(names)) == len(names), f"{name}.__all__ lists a name twice"
    namespace = {}
    exec(f"from {name} import *", namespace)  # AttributeError if __all__ lists a missing name
    assert set(names) <= set(namespace)


def test_the_walk_finds_the_layers():
    found = set(modules())
    assert {
        "wingopt.forward.solve",
        "wingopt.model.energy",
        "wingopt.results.shape",
        "wingopt.solvers.ipopt",
        "wingopt.references.bvp",
        "wingopt.inverse.infer",
        "wingopt.inverse.estimators.shape",
        "wingopt.inverse.pressure",
    } <= found
