"""Inference with veins: kappa(s) and the vein tensions t_i >= 0 together, from a margin and its
junctions.

The model (:mod:`wingopt.model.veins`): vein i meets the margin at s_i and pulls it towards its
anchor b_i with tension t_i, a point force f_i = t_i u_i, u_i = (b_i - r_i) / |b_i - r_i|.  With
pinned ends and no pressure the moment balance of [s, L] about r(s) is linear in the tensions,

    kappa phi' = N(s; t) = -y + sum_i t_i G_i(s),
    G_i(s) = lam_i (d - x) + H(s_i - s) [(x_i - x) u_iy - (y_i - y) u_ix],
    lam_i = -(x_i u_iy - y_i u_ix) / d,

so on the smoothed margin (x, y, phi') the unknowns (kappa at the nodes, t) enter one linear
least-squares problem: min |W (phi' P k - N(t))|^2 + lam |D k|^2, k >= 0, t >= 0 (NNLS on the
stacked system), the moment least squares of :mod:`wingopt.inverse.estimators.lsq` (``method="lsq"``)
with the tensions as extra columns.  The roughness weight lam follows the discrepancy
principle: the largest lam whose kappa-alone fit leaves a mean-square moment residual at most
the contour noise variance above the least one (the moment -y carries the noise of y); both
models use it.  Without the penalty
every t would fit exactly (kappa = N(t) / phi'); the penalty on kappa's roughness is what lets the
data choose t: a vein explains a kink of kappa phi' at its junction that kappa alone must bend for.

Anchors: the caller gives them.  :func:`anchors_from_landmarks` puts every vein's anchor at one
landmark (for the ml-morph *Drosophila* set, landmark 12: the basal-most vein landmark, on the
hinge cut, where the longitudinal veins converge; veins L2-L5 are nearly straight, so the line
from the junction to it follows the vein's direction, and the inner vein landmarks 7-11 sit on
crossveins and junctions that do not map one-to-one onto L2-L5).

Model choice: K-fold cross-validation over contiguous margin stretches (``folds`` blocks of s):
both models are fitted without a block and predict its moment balance; the lower summed squared
error wins (``VeinEstimate.preferred``).

Every estimate checks itself: kappa and the tensions are forward-solved together
(``Scene(veins=...)``, :func:`wingopt.solve`) and the rebuilt margin must lie within
``max_rebuild_error`` of the data (``REBUILD_MISS`` otherwise; ``NOT_CONVERGED`` when the solve
fails).  The kappa-alone fit of the same least squares is rebuilt the same way.

Tension bound (:func:`vein_pressure_interval`): the total pressures P with a kappa >= 0 fit, with
and without veins, by one rule: P is admitted when the least violation of sgn(phi') N >= 0 on
the window (minimised over 0 <= t_i <= ``tension_cap`` by a linear programme) does not exceed
the tolerance.

The moment least squares and the pressure interval live in :mod:`wingopt.inverse.veins_lsq`, the
shape-space fit with veins in :mod:`wingopt.inverse.veins_shape`; every public name is re-exported
here.
"""

from __future__ import annotations

from wingopt.inverse.veins_lsq import (
    VeinEstimate,
    anchors_from_landmarks,
    fitted_geometry,
    infer_with_veins,
    roughness,
    vein_moments,
    vein_pressure_interval,
)
from wingopt.inverse.veins_shape import ShapeVeinFit, fit_shape_with_veins

__all__ = [
    "VeinEstimate",
    "infer_with_veins",
    "fitted_geometry",
    "ShapeVeinFit",
    "fit_shape_with_veins",
    "vein_moments",
    "anchors_from_landmarks",
    "vein_pressure_interval",
    "roughness",
]
