"""Inverse layer: a wing contour in, kappa(s) out.

- :mod:`.contour`: images, masks and CSVs to an ordered margin from hinge to
  hinge; normalisation and smoothing;
- :mod:`.methods`: the estimators and :func:`infer_stiffness`, the
  :class:`StiffnessEstimate` result, the pressure interval and tension study.
"""
from .methods import StiffnessEstimate, infer_stiffness, pressure_interval, tension_study

__all__ = ["StiffnessEstimate", "infer_stiffness", "pressure_interval", "tension_study"]
