"""Every module's public names import: ``from m import *`` works for each module of wingopt."""

import importlib
import pkgutil
import subprocess
import sys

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
        "wingopt.discretisation.energy",
        "wingopt.results.shape",
        "wingopt.solvers.ipopt",
        "wingopt.references.bvp",
        "wingopt.inverse.infer",
        "wingopt.inverse.estimators.shape",
        "wingopt.inverse.pressure",
    } <= found


def test_import_wingopt_leaves_the_drawing_and_image_stacks_unloaded():
    """``import wingopt`` in a fresh process loads neither matplotlib's pyplot (nor its 3-D
    toolkit) nor scipy.stats, scipy.signal or scikit-image's readers: they load when a function
    draws, finds junction peaks or reads an image (the lazy attributes of wingopt.plotting and
    wingopt.inverse)."""
    heavy = (
        "matplotlib.pyplot",
        "mpl_toolkits.mplot3d",
        "scipy.stats",
        "scipy.signal",
        "skimage.io",
    )
    code = f"import sys, wingopt; print(','.join(m for m in {heavy!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"import wingopt loaded {out.stdout.strip()}"
    # and the lazy names still resolve
    code = (
        "import sys, wingopt, wingopt.imaging as im; from wingopt.studies import synthetic_margin; "
        "im.margin.load_margin; wingopt.plotting.diagram.draw_diagram; "
        "print('scipy.signal' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"
