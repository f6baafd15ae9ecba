"""Every public function and class that the API reference documents has an Examples section
with a doctest that checks an output (the doctests run in ``pytest --doctest-modules wingopt``,
tools/test.sh).  The list of documented objects is the reference's own (``docs/_api.py``), so a
new public name is held to the rule without editing this file."""

import doctest
import importlib
import importlib.util
import inspect
from pathlib import Path

import pytest

_API = Path(__file__).resolve().parents[1] / "docs" / "_api.py"


def _documented():
    spec = importlib.util.spec_from_file_location("_wingopt_docs_api", _API)
    api = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(api)
    seen, names = set(), []
    for modname, _ in api.MODULES:
        mod = importlib.import_module(modname)
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)) or id(obj) in seen:
                continue
            seen.add(id(obj))
            names.append((f"{modname}.{name}", obj))
    return names


DOCUMENTED = _documented()


@pytest.mark.parametrize("dotted, obj", DOCUMENTED, ids=[d for d, _ in DOCUMENTED])
def test_has_a_checked_example(dotted, obj):
    doc = inspect.getdoc(obj) or ""
    assert "\nExamples\n--------\n" in doc, f"{dotted} has no Examples section"
    section = doc.split("\nExamples\n--------\n", 1)[1]
    examples = doctest.DocTestParser().get_examples(section)
    assert examples, f"{dotted}: its Examples section has no doctest"
    assert any(ex.want.strip() for ex in examples), f"{dotted}: no example checks an output"


def test_the_reference_lists_the_main_api():
    names = {d for d, _ in DOCUMENTED}
    assert {"wingopt.solve", "wingopt.infer_stiffness", "wingopt.Scene"} <= names
    assert len(names) > 150
