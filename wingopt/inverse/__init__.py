r"""Inverse layer: a wing contour in, kappa(s) out.

Model (nondimensional, L = F = 1, pinned at both hinges).  With the chord along
+x from r(0) = 0 to r(1) = (d, 0) and c = r(1)/2, the equilibrium
``(kappa phi')' = -sin phi + p u.(r - c)`` integrates once to the moment balance

    kappa(s) phi'(s) = N(s) := C - y(s) + (p/2) (|r(s) - c|^2 - |c|^2),   C = kappa(0) phi'(0) = 0.

Sign convention: the margin runs clockwise (up, over, down) above the chord;
p > 0 pushes it outward and increases the blade area, p < 0 is blade tension.
The *total pressure* is ``P = p d`` (the paper's ``p |r(L)|`` in units of F).

The inverse layer takes a margin (from :mod:`wingopt.imaging`, which turns images, masks
and contour files into an ordered margin from hinge to hinge) on to kappa:

- :mod:`.moment`: the moment balance N(s) every estimator starts from;
- :mod:`.estimators`: one module per method, each a small frozen options object
  that owns its ``estimate`` (the :class:`~.estimators.base.Estimator` protocol):
  ``shape`` (default, on :mod:`.fit`, the shape-space fit: :mod:`.fit_problem` its NLP,
  :mod:`.regularisation` its smoothing weight, :mod:`.resolution` kappa at another N),
  ``output``, ``lsq`` (with its GCV, NNLS and active-set linear algebra), ``paper``, ``closed``;
- :mod:`.estimate`: the :class:`StiffnessEstimate` result and its own check, the
  forward rebuild of the returned kappa;
- :mod:`.envelope`: the default band, the envelope of every profile that fits, on the
  linearised model of :mod:`.envelope_linear` (with the tube where it binds: the convex
  QCQP of :mod:`.qcqp`) and IPOPT where it cannot stand;
  :mod:`.features` reads what an envelope certifies;
- :mod:`.bootstrap`: the bootstrap band of the reported estimator;
- :mod:`.infer`: :func:`infer_stiffness`, the one public entry point (smoothing,
  estimator, rebuild, band);
- :mod:`.pressure`: the kappa >= 0 pressure interval and the tension study;
- :mod:`.veins` (:mod:`.veins_lsq`, :mod:`.veins_shape`) and :mod:`.junctions`: inference
  with vein cables, and where the veins meet the margin.

Studies over many wings (synthetic margins, alignment, the morphospace, group comparisons)
live in :mod:`wingopt.studies`.

The image-stage modules that used to live here (``wingopt.inverse.image``, ``segmentation``,
``raster``, ``frame``, ``hinge``, ``margin``, ``smoothing``, ``polyline``) and the study modules
(``morphospace``, ``alignment``, ``wing_profile``, ``synthetic``) still import from their old
paths, with a :class:`DeprecationWarning` (:data:`MOVED`); the old paths go in the next release.
"""

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

from .bootstrap import stiffness_band
from .estimate import StiffnessEstimate
from .estimators import (
    METHODS,
    ClosedForm,
    MomentLeastSquares,
    OutputFit,
    PaperScheme,
    ShapeSpace,
)
from .infer import infer_stiffness
from .moment import moment_balance
from .pressure import TensionStudy, pressure_interval, tension_study

#: Old module paths and where the modules now live (imported with a DeprecationWarning).
MOVED = {
    **{
        f"{__name__}.{m}": f"wingopt.imaging.{m}"
        for m in ("image", "segmentation", "raster", "frame", "hinge", "margin", "smoothing")
        + ("polyline",)
    },
    **{
        f"{__name__}.{m}": f"wingopt.studies.{m}"
        for m in ("morphospace", "alignment", "wing_profile", "synthetic")
    },
}
#: Old names of this package and their new homes (with a DeprecationWarning).
MOVED_NAMES = {"synthetic_margin": "wingopt.studies.synthetic"}


def _moved(old: str, new: str) -> None:
    warnings.warn(
        f"{old} moved to {new}; import it from there (the old path goes in the next release)",
        DeprecationWarning,
        stacklevel=3,
    )


class _MovedModule(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Import an old module path as the module at its new home, with a DeprecationWarning."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        _moved(spec.name, MOVED[spec.name])
        return importlib.import_module(MOVED[spec.name])

    def exec_module(self, module):  # the module at its new home is already executed
        pass


if not any(isinstance(f, _MovedModule) for f in sys.meta_path):
    sys.meta_path.insert(0, _MovedModule())


def __getattr__(name):
    if name in MOVED_NAMES:
        _moved(f"{__name__}.{name}", f"{MOVED_NAMES[name]}.{name}")
        return getattr(importlib.import_module(MOVED_NAMES[name]), name)
    if f"{__name__}.{name}" in MOVED:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "StiffnessEstimate",
    "infer_stiffness",
    "pressure_interval",
    "tension_study",
    "TensionStudy",
    "stiffness_band",
    "moment_balance",
    "METHODS",
    "ShapeSpace",
    "OutputFit",
    "MomentLeastSquares",
    "PaperScheme",
    "ClosedForm",
]
