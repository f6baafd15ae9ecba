r"""Inverse layer: a wing contour in, kappa(s) out.

Model (nondimensional, L = F = 1, pinned at both hinges).  With the chord along
+x from r(0) = 0 to r(1) = (d, 0) and c = r(1)/2, the equilibrium
``(kappa phi')' = -sin phi + p u.(r - c)`` integrates once to the moment balance

    kappa(s) phi'(s) = N(s) := C - y(s) + (p/2) (|r(s) - c|^2 - |c|^2),   C = kappa(0) phi'(0) = 0.

Sign convention: the margin runs clockwise (up, over, down) above the chord;
p > 0 pushes it outward and increases the blade area, p < 0 is blade tension.
The *total pressure* is ``P = p d`` (the paper's ``p |r(L)|`` in units of F).

Modules, in the order a margin meets them:

- :mod:`.polyline`: checks and measures on polylines (NumPy only);
- :mod:`.image`: reading images and contour CSVs;
- :mod:`.segmentation`: the wing mask of an image (:func:`~.segmentation.wing_mask`) and its outline;
- :mod:`.raster`: the segmentation's morphology and its working-size block averaging;
- :mod:`.hinge`: the hinge points and the margin cut out of an outline;
- :mod:`.frame`: the outline along the image frame; a wing the frame cuts beyond its hinge
  is a ``TRUNCATED`` failure (:func:`~.frame.with_frame_check`);
- :mod:`.margin`: :func:`~.margin.load_margin`, a file to an ordered margin from hinge to hinge;
- :mod:`.smoothing`: curvature content, normalisation and smoothing of a margin
  (:class:`~.smoothing.SmoothMargin`);
- :mod:`.moment`: the moment balance N(s) every estimator starts from;
- :mod:`.estimators`: one module per method, each a small frozen options object
  that owns its ``estimate`` (the :class:`~.estimators.base.Estimator` protocol):
  ``shape`` (default, on :mod:`.fit`, the shape-space fit), ``output``, ``lsq`` (with
  its GCV, NNLS and active-set linear algebra), ``paper``, ``closed``;
- :mod:`.estimate`: the :class:`StiffnessEstimate` result and its own check, the
  forward rebuild of the returned kappa;
- :mod:`.envelope`: the default band, the envelope of every profile that fits, on the
  linearised model of :mod:`.envelope_linear` with IPOPT where it cannot stand;
- :mod:`.bootstrap`: the bootstrap band of the reported estimator;
- :mod:`.infer`: :func:`infer_stiffness`, the one public entry point (smoothing,
  estimator, rebuild, band);

The image stage (:mod:`.margin`, :mod:`.segmentation`, ...) loads on first use
(``wingopt.inverse.margin``), so that ``import wingopt`` does not load scikit-image's readers.
- :mod:`.pressure`: the kappa >= 0 pressure interval and the tension study;
- :mod:`.synthetic`: margins from the independent shooting reference;
- :mod:`.morphospace`: many profiles at once (PCA of log kappa).
"""

import importlib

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

#: Names loaded on first use (``wingopt.inverse.synthetic_margin``): their modules pull in
#: scipy.signal (the junction profiles), which ``import wingopt`` does not need.
_LAZY = {"synthetic_margin": "synthetic"}
#: Submodules loaded on first attribute access (``wingopt.inverse.margin``): the image stage
#: (scikit-image's readers, scipy.ndimage), needed only when a file is read.
_SUBMODULES = ("margin", "image", "segmentation", "hinge", "frame", "raster")


def __getattr__(name):
    if name in _LAZY:
        module = importlib.import_module(f"{__name__}.{_LAZY[name]}")
        value = getattr(module, name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "StiffnessEstimate",
    "infer_stiffness",
    "pressure_interval",
    "tension_study",
    "TensionStudy",
    "synthetic_margin",
    "stiffness_band",
    "moment_balance",
    "METHODS",
    "ShapeSpace",
    "OutputFit",
    "MomentLeastSquares",
    "PaperScheme",
    "ClosedForm",
]
