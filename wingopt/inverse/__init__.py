"""Inverse layer: a wing contour in, kappa(s) out.

- :mod:`.image`: reading images and contour CSVs, checking polylines;
- :mod:`.segmentation`: the wing mask of an image (:func:`~.segmentation.wing_mask`) and its outline;
- :mod:`.hinge`: the hinge points and the margin cut out of an outline;
- :mod:`.margin`: :func:`~.margin.load_margin`, a file to an ordered margin from hinge to hinge;
- :mod:`.smoothing`: curvature content, normalisation and smoothing of a margin;
- :mod:`.fit`: the shape-space fit;
- :mod:`.methods`: the estimators and :func:`infer_stiffness`, the
  :class:`StiffnessEstimate` result, the pressure interval and tension study.
"""
from .methods import StiffnessEstimate, infer_stiffness, pressure_interval, tension_study

__all__ = ["StiffnessEstimate", "infer_stiffness", "pressure_interval", "tension_study"]
