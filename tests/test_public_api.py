"""Every module of the inverse layer has an importable ``__all__``."""
import importlib
import pkgutil

import pytest

import wingopt.inverse

MODULES = sorted(m.name for m in pkgutil.walk_packages(wingopt.inverse.__path__, "wingopt.inverse."))


def test_the_walk_finds_the_layout():
    assert {"wingopt.inverse.infer", "wingopt.inverse.estimators.shape", "wingopt.inverse.pressure"} <= set(MODULES)


@pytest.mark.parametrize("name", ["wingopt.inverse", *MODULES])
def test_star_import(name):
    module = importlib.import_module(name)
    assert isinstance(module.__all__, (list, tuple)) and module.__all__, name
    missing = [n for n in module.__all__ if not hasattr(module, n)]
    assert not missing, f"{name}.__all__ lists names it lacks: {missing}"
    namespace = {}
    exec(f"from {name} import *", namespace)          # noqa: S102
    assert set(module.__all__) <= set(namespace)
