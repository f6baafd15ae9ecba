"""Every public function of the top-level API, and the main function of each subpackage, has
an Examples section (run as doctests by ``pytest --doctest-modules wingopt`` in tools/test.sh)."""
import doctest
import importlib
import inspect

import pytest

import wingopt

MAIN_FUNCTIONS = [
    "wingopt.discretisation.joint_stiffness", "wingopt.results.hausdorff",
    "wingopt.inverse.estimators.method_options", "wingopt.inverse.fit.fit_shape",
    "wingopt.inverse.envelope.stiffness_envelope", "wingopt.references.shoot",
    "wingopt.references.elliptic_uniform", "wingopt.io.load_scene", "wingopt.io.tps.read_tps",
    "wingopt.vertex.build_tissue", "wingopt.batch.infer_many", "wingopt.cli.main",
    "wingopt.design.live_solve", "wingopt.model.profiles.named",
]


def _resolve(dotted):
    module, _, name = dotted.rpartition(".")
    return getattr(importlib.import_module(module), name)


def _top_level_functions():
    return [f"wingopt.{n}" for n in wingopt.__all__ if inspect.isfunction(getattr(wingopt, n))]


@pytest.mark.parametrize("dotted", _top_level_functions() + MAIN_FUNCTIONS)
def test_has_a_checked_example(dotted):
    obj = _resolve(dotted)
    doc = inspect.getdoc(obj) or ""
    assert "\nExamples\n--------\n" in doc, f"{dotted} has no Examples section"
    examples = doctest.DocTestParser().get_examples(doc)
    assert examples, f"{dotted}: its Examples section has no doctest"
    assert any(ex.want.strip() for ex in examples), f"{dotted}: no example checks an output"


def test_the_list_covers_the_top_level_api():
    # a new top-level function is held to the same rule without editing this file
    assert "wingopt.solve" in _top_level_functions()
    assert len(_top_level_functions()) >= 10
