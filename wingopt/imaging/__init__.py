"""The image stage: an image, mask or contour file in, an ordered margin from hinge to hinge out.

Modules, in the order a picture meets them:

- :mod:`.polyline`: checks and measures on polylines (NumPy only);
- :mod:`.image`: reading images and contour CSVs;
- :mod:`.segmentation`: the wing mask of an image (:func:`~.segmentation.wing_mask`) and its outline;
- :mod:`.raster`: the segmentation's morphology and its working-size block averaging;
- :mod:`.hinge`: the hinge points and the margin cut out of an outline;
- :mod:`.frame`: the outline along the image frame; a wing the frame cuts beyond its hinge
  is a ``TRUNCATED`` failure (:func:`~.frame.with_frame_check`);
- :mod:`.margin`: :func:`~.margin.load_margin`, a file to an ordered margin from hinge to hinge;
- :mod:`.smoothing`: curvature content, normalisation and smoothing of a margin
  (:class:`~.smoothing.SmoothMargin`).

The inverse layer (:mod:`wingopt.inverse`) takes the margin on to kappa.  The readers
(:mod:`.image` and what imports it: scikit-image) load on first use, so that
``import wingopt`` does not load them.
"""

import importlib

from .polyline import validate_points
from .smoothing import SmoothMargin, smooth_margin

#: Names loaded on first use, and their modules.
_LAZY = {"load_margin": "margin", "wing_mask": "segmentation"}
#: Submodules loaded on first attribute access (``wingopt.imaging.margin``).
_SUBMODULES = ("image", "segmentation", "raster", "frame", "hinge", "margin")


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["load_margin", "wing_mask", "smooth_margin", "SmoothMargin", "validate_points"]
