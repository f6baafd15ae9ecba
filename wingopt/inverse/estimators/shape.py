"""Method ``"shape"`` (the default): fit the discrete shape, get kappa algebraically.

The fit itself is :func:`wingopt.inverse.fit.fit_shape`: the margin is fitted within the
shapes the model can reach, kappa follows algebraically from the first integral, and the
fitted curve is an exact discrete equilibrium of it.  This module holds the method's
options (:class:`ShapeSpace`), the second start traversed the other way round, and the
mapping of that fit back to the margin's frame (:func:`fit_in_frame`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from wingopt.imaging.smoothing import SmoothMargin, smooth_margin
from wingopt.inverse.estimate import FittedCurve, StiffnessEstimate
from wingopt.inverse.estimators.base import estimate_from_kappa
from wingopt.inverse.fit import FIT_TOLERANCE, fit_shape

__all__ = ["ShapeSpace", "MINIMAX_FRACTION", "fit_in_frame"]

log = logging.getLogger(__name__)

#: The shape fit aims for a largest data-to-fit distance of this fraction of ``max_rebuild_error``
#: (Lawson refits when least squares does not reach it), leaving the rest for the rebuild's own
#: distance from the fit (at most :data:`wingopt.inverse.estimate.EQUILIBRIUM_FRACTION`,
#: typically a few tenths of a percent of L).
MINIMAX_FRACTION = 0.75


@dataclass(frozen=True)
class ShapeSpace:
    """The default method: fit the discrete *shape*, get kappa algebraically.

    The unknowns are the segment angles of an N-segment curve kept in the set
    of shapes the model can reach (moment and curvature of one sign, kappa
    capped at ``contrast`` times the uniform rod's for the data's chord); each
    such curve is an exact discrete equilibrium of
    kappa_j = h (-y_j + p G_j) / (theta_j - theta_{j-1}).  The fit minimises the
    distance to the data plus a penalty on (log kappa)'' whose weight is the
    continuum problem's: the largest weight whose RMS misfit is ``1 + fit_tolerance``
    times the misfit floor (the best fit's, with the contour noise it absorbed added
    back), so that ``segments`` sets the discretisation alone.  See
    :mod:`wingopt.inverse.fit`; ``band="envelope"`` bounds every profile that fits
    (:mod:`wingopt.inverse.envelope`).

    The chord of the fitted curve may differ from the data's by at most
    ``chord_slack`` (margin lengths; default half the allowed rebuild distance):
    the posterior hinge is a data point like any other, and the rebuild is judged
    by its largest distance, which a free end would otherwise take.

    For the same reason, when the least-squares fit lies farther than
    ``MINIMAX_FRACTION`` of the allowed rebuild distance from some data point, up
    to ``minimax_rounds`` Lawson refits move it towards the minimax fit (0: least
    squares only); the rest of the allowance is left for the rebuild's distance
    from the fit.

    ``max_segments``: when the fitted curve is not resolved at ``segments`` (it is not the
    equilibrium of its own kappa at twice the resolution), the fit is repeated at twice the
    segments, up to this many (:meth:`finer`).

    ``reverse_start``: when the fit's own rebuild still misses, the margin is fitted
    once more traversed the other way round (a second start of the nonconvex fit;
    the model is symmetric under s -> 1 - s), and the closer fit is kept
    (``reversed_fit`` says which).

    Examples
    --------
    The fit alone (no rebuild check) at 40 segments on a clean synthetic margin:

    >>> import numpy as np, wingopt
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> geom = smooth_margin(np.c_[shape.x, shape.y])
    >>> mid = (geom.s > 0.1) & (geom.s < 0.9)
    >>> from wingopt.inverse import ShapeSpace
    >>> est = ShapeSpace(segments=40).estimate(geom, 0.0)
    >>> est.success, est.method, est.info["segments"]
    (True, 'shape', 40)
    >>> bool(np.max(np.abs(est.kappa[mid] / k(geom.s[mid]) - 1)) < 0.02)
    True
    """

    name = "shape"
    segments: int = 120  # the resolution trade: benchmarks/inference_resolution.py
    contrast: float = 100.0
    chord_slack: float | None = None
    minimax_rounds: int = 6
    reverse_start: bool = True
    fit_tolerance: float = FIT_TOLERANCE
    max_segments: int = 480

    def finer(self):
        """These options at twice the segments (None beyond ``max_segments``): the refinement
        :func:`~wingopt.inverse.infer.infer_stiffness` makes when the fitted curve is not the
        equilibrium of its kappa at another resolution (discretisation, not smoothing)."""
        return (
            replace(self, segments=2 * self.segments)
            if 2 * self.segments <= self.max_segments
            else None
        )

    def estimate(
        self, geom: SmoothMargin, pressure: float, *, max_rebuild_error: float = 0.02
    ) -> StiffnessEstimate:
        """The shape fit on ``geom`` at pressure p L / F (see :class:`~.base.Estimator`); the fit
        aims within ``MINIMAX_FRACTION * max_rebuild_error`` of the data."""
        fit, reversed_fit = _shape_fits(geom, pressure, self, max_rebuild_error)
        theta, xy, sf, kf = fit_in_frame(fit, geom, reversed_fit)
        k = np.exp(np.interp(geom.s, sf, np.log(kf)))
        info = {
            "theta": theta,
            "fitted": xy,
            "alpha": fit.alpha,
            "misfit": fit.misfit,
            "noise": fit.noise,
            "kappa_max": fit.kappa_max,
            "cap_active": fit.active,
            "segments": self.segments,
            "kappa_joints": (sf, kf),
            "solves": fit.solves,
            "fit_largest_distance": fit.largest,
            "minimax_refits": fit.minimax_refits,
            "reversed_fit": reversed_fit,
            "anchor": xy[0].copy(),
        }
        info["shape_fit"] = fit  # for reading; the layers use the typed fields
        curve = FittedCurve(
            theta=theta, nodes=xy, s_joints=sf, kappa_joints=kf, anchor=xy[0].copy()
        )
        conv = fit.success
        msg = (
            ("shape fit converged" if conv else "shape fit did not converge")
            + f" ({fit.message}"
            + (
                "; fitted hinge to hinge the other way round, whose rebuild lies closer"
                if reversed_fit
                else ""
            )
            + ")"
        )
        return estimate_from_kappa(
            geom,
            pressure,
            self.name,
            k,
            info,
            converged=conv,
            message=msg,
            nit=fit.nit,
            curve=curve,
            shape_fit=fit,
            reversed_fit=reversed_fit,
        )


def _shape_fits(geom, p, opts, max_rebuild_error):
    """The shape fit, and a second start traversed the other way when the first would miss.

    The model is symmetric under reversing the margin (s -> 1 - s), but the fit is a
    nonconvex problem solved locally, and on hard margins its two traversals end in
    different local optima (on a turned *Drosophila* photograph whose hinges swap,
    1.61 % against 2.02 % of L).  When the fit's own rebuild at 2N lies farther than
    ``max_rebuild_error`` from the data, the margin is fitted again hinge to hinge the
    other way round (the same smoothing window: ``geom.window``) and the fit whose rebuild lies closer
    is kept.  Returns (fit, reversed?).
    """
    slack = opts.chord_slack if opts.chord_slack is not None else 0.5 * max_rebuild_error
    kw = dict(
        segments=opts.segments,
        contrast=opts.contrast,
        fix_chord=slack,
        max_distance=MINIMAX_FRACTION * max_rebuild_error,
        minimax_rounds=opts.minimax_rounds,
        fit_tolerance=opts.fit_tolerance,
    )
    fit = fit_shape(geom, p, **kw)
    if not (opts.reverse_start and fit.largest > max_rebuild_error):
        return fit, False
    back = smooth_margin(
        geom.normalised.to_input(geom.data)[::-1], smoothing=geom.window, samples=geom.s.size
    )
    other = fit_shape(back, p, **kw)
    log.info(
        "shape fit: rebuild distance %.4g this way, %.4g the other way round",
        fit.largest,
        other.largest,
    )
    flip = bool(other.success and other.largest < fit.largest)
    kept = other if flip else fit
    return replace(kept, solves=fit.solves + other.solves, nit=fit.nit + other.nit), flip


def fit_in_frame(fit, geom: SmoothMargin, reversed_fit: bool):
    """(theta (N,), nodes (N+1, 2), joint s, joint kappa) of a fit in ``geom``'s frame.

    A fit of the reversed margin lives in its own normalised frame (``fit.normalised``
    maps it to the input's, ``geom.normalised`` from there to ``geom``'s): its nodes are
    mapped back and traversed the other way, its angles follow from the mapped nodes, and
    kappa(s) becomes kappa(1 - s) (the same smoothing window gives the same smoothed length,
    so the length unit is the same).  Its first node is then the posterior end of that fit,
    within the chord slack of the anterior hinge: the rebuild is placed there
    (``FittedCurve.anchor``).
    """
    sf, kf = fit.kappa_full()
    if not reversed_fit:
        return fit.theta, fit.xy, sf, kf
    xy = geom.normalised.from_input(fit.normalised.to_input(fit.xy))[::-1]
    d = np.diff(xy, axis=0)
    theta = np.arctan2(d[:, 1], d[:, 0])
    return theta, xy, (1.0 - sf)[::-1], kf[::-1]
