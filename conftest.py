"""pytest hooks for the whole repository.

A doctest (an Examples section of the library) that needs an optional dependency -- the
``batch`` extra's pandas and dask, the ``design`` extra's Panel and Bokeh -- is skipped, not
failed, when that dependency is not installed.
"""

import doctest

import pytest

OPTIONAL = {"pandas", "dask", "distributed", "panel", "bokeh", "playwright"}


def _missing_optional(exc) -> str | None:
    if isinstance(exc, doctest.UnexpectedException):
        exc = exc.exc_info[1]
    while exc is not None:
        if isinstance(exc, ModuleNotFoundError) and (exc.name or "").split(".")[0] in OPTIONAL:
            return exc.name
        exc = exc.__cause__ or exc.__context__
    return None


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    try:
        return (yield)
    except doctest.UnexpectedException as exc:
        name = _missing_optional(exc)
        if name is None or not isinstance(item, pytest.DoctestItem):
            raise
        pytest.skip(f"{item.name} needs the optional {name}")
