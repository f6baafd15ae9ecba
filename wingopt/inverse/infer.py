"""The one public entry point of the inverse layer: :func:`infer_stiffness`.

It smooths the margin, runs one estimator (:mod:`wingopt.inverse.estimators`), checks the
answer by a forward solve (:func:`wingopt.inverse.estimate.with_rebuild`) and attaches a band
(:func:`_attach_band`, the one place the ``band`` argument is read): by default
(``band="auto"``) the envelope of every profile that fits (:mod:`wingopt.inverse.envelope`),
with the default method; ``band=0`` or ``"none"`` leaves it out.  The layers hand their
results on in typed fields of :class:`~wingopt.inverse.estimate.StiffnessEstimate`
(``curve``, ``shape_fit``, ``envelope``, ``second_smoothing``), not through ``info``.

A second smoothing (:func:`_second_smoothing`): the margin's smoothed length is the unit of
length, and on some noise realisations GCV picks a window of about 1 % of L that follows the
noise, so the smoothed curve is longer than the margin by 0.5-3 %.  The shape fit (a curve of
length exactly 1) then cannot lie on the data: its misfit floor is several times the noise, it
settles on a polygon with stretches at the kappa cap, and kappa is off by factors of ten while
the rebuild still passes.  When the default method's fit lies farther than
``2 x`` the noise from the data and the GCV curve is longer than the noise rule's (the
discrepancy principle, ``smoothing="noise"``) by more than :data:`LENGTH_INFLATION`, the
estimate is repeated on the noise rule's smoothing and the one whose fit lies closer to the
data (misfit floor in input units) is kept.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import replace

import numpy as np

from wingopt import imaging  # its readers (imaging.margin) load when a path is read
from wingopt._checks import real
from wingopt.imaging.polyline import validate_points
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH, curvature_content, smooth_margin
from wingopt.inverse.bootstrap import DEFAULT_REPLICATES, stiffness_band
from wingopt.inverse.envelope import RESOLUTION_LENGTH, stiffness_envelope
from wingopt.inverse.estimate import SecondSmoothing, StiffnessEstimate, with_rebuild
from wingopt.inverse.estimators import DEFAULT_METHOD, method_options
from wingopt.results.status import Status
from wingopt.solvers.options import SolverOptions

log = logging.getLogger(__name__)

__all__ = ["infer_stiffness", "parse_band", "resolve_band", "LENGTH_INFLATION", "MAX_REPLICATES"]

#: A GCV smoothing whose curve is longer than the noise rule's by more than this fraction is
#: taken to follow the noise (module docstring).  On 27 model-made wings (noise 1e-4 .. 1e-3 L)
#: the wings whose fit stayed far from the data had 0.49-3.2 %, the others at most 0.03 %;
#: photographs, whose window is raised to ``IMAGE_MIN_WIDTH``, have 0.
LENGTH_INFLATION = 1e-3
#: The second smoothing is tried only when the fit's misfit floor exceeds this many noise sigmas.
FLOOR_NOISE_RATIO = 2.0


def _check_pressure(pressure, total_pressure, chord):
    if total_pressure is not None:
        if pressure not in (None, 0.0, 0):
            raise ValueError("give either pressure (p L / F) or total_pressure (p d / F), not both")
        try:
            total_pressure = float(total_pressure)
        except (TypeError, ValueError):
            raise TypeError("total_pressure must be a real number") from None
        if not np.isfinite(total_pressure):
            raise ValueError(f"total_pressure must be finite, got {total_pressure}")
        return total_pressure / chord
    try:
        p = float(0.0 if pressure is None else pressure)
    except (TypeError, ValueError):
        raise TypeError(f"pressure must be a real number, got {type(pressure).__name__}") from None
    if not np.isfinite(p):
        raise ValueError(f"pressure must be finite, got {p}")
    return p


#: Most bootstrap replicates a band may ask for (each is a whole estimate).
MAX_REPLICATES = 1000
_BAND_HELP = (
    "band must be 'auto' (the envelope with the default method, else none), 'envelope', "
    "'none' or 0 (no band), 'bootstrap' or a number of bootstrap replicates "
    f"(2 .. {MAX_REPLICATES})"
)


def resolve_band(band, method: str = "shape"):
    """The band ``band`` names for an estimator called ``method``: ``"auto"`` is the envelope for
    the default method ``"shape"`` (the only one with an envelope) and no band (0) for the others;
    any other value is returned as it is, after :func:`parse_band` has checked it.

    Examples
    --------
    >>> from wingopt.inverse.infer import resolve_band
    >>> resolve_band("auto"), resolve_band("auto", "lsq"), resolve_band("none"), resolve_band(20)
    ('envelope', 0, 'none', 20)
    """
    if isinstance(band, str) and band == "auto":
        return "envelope" if method == "shape" else 0
    parse_band(band)
    return band


def parse_band(band):
    """``(kind, replicates)`` asked for by ``infer_stiffness(band=...)``; kind None: no band.

    0, None or ``"none"``: no band; an int from 2 to :data:`MAX_REPLICATES`: that many bootstrap
    replicates; ``"bootstrap"``: ``DEFAULT_REPLICATES``; ``"envelope"`` (and ``"auto"``, the
    default, with the default method -- :func:`resolve_band`): the envelope of every profile
    that fits (replicates 0).  Raises ValueError or TypeError naming ``band`` otherwise.

    Examples
    --------
    >>> from wingopt.inverse.infer import parse_band
    >>> parse_band("envelope"), parse_band("none"), parse_band(0), parse_band(50)
    (('envelope', 0), (None, 0), (None, 0), ('bootstrap', 50))
    >>> parse_band(1)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: band must be 'auto' (...), ... a number of bootstrap replicates (2 .. 1000), got 1
    """
    if isinstance(band, (bool, np.bool_)):
        raise TypeError(f"{_BAND_HELP}, got {band!r}")
    if isinstance(band, str):
        if band == "bootstrap":
            return "bootstrap", DEFAULT_REPLICATES
        if band in ("envelope", "auto"):
            return "envelope", 0
        if band == "none":
            return None, 0
        raise ValueError(f"{_BAND_HELP}, got {band!r}")
    if band is None:
        return None, 0
    if isinstance(band, (int, np.integer)):
        if band == 0:
            return None, 0
        if band > MAX_REPLICATES:
            raise ValueError(
                f"band: at most {MAX_REPLICATES} bootstrap replicates (each is a whole "
                f"estimate), got {band}"
            )
        if band < 2:
            raise ValueError(f"{_BAND_HELP}, got {band}")
        return "bootstrap", int(band)
    raise TypeError(f"{_BAND_HELP}, got {type(band).__name__}")


def _attach_band(
    est: StiffnessEstimate, band, *, points, opts, seed: int, resolution_length: float, solver=None
) -> StiffnessEstimate:
    """``est`` with the band ``band`` asks for (``band``, ``band_kind``, ``envelope``; ``info["band"]``
    records the request).

    The one dispatch on the kind of band: ``"bootstrap"`` re-runs the reported estimator
    ``opts`` on resampled contour noise (:mod:`wingopt.inverse.bootstrap`); ``"envelope"``
    bounds every admissible profile of the shape fit (:mod:`wingopt.inverse.envelope`).
    """
    kind, replicates = parse_band(band)
    if kind is None:
        return est
    if kind == "envelope":
        return _with_envelope(est, resolution_length, solver)
    lo, hi = stiffness_band(
        points,
        pressure=est.pressure,
        method=opts,
        replicates=replicates,
        seed=seed,
        geom=est.geometry,
        max_rebuild_error=est.max_rebuild_error,
    )
    return replace(
        est,
        band=np.vstack([lo, hi]),
        band_kind=kind,
        info={
            **est.info,
            "band": {"kind": kind, "replicates": replicates, "level": 0.9, "seed": seed},
        },
    )


def _checked(opts, geom, p, max_rebuild_error, rebuild):
    """One estimate of ``opts`` on ``geom``, with its rebuild check when asked for."""
    est = opts.estimate(geom, p, max_rebuild_error=max_rebuild_error)
    est = replace(est, max_rebuild_error=max_rebuild_error)
    if rebuild and est.success:
        est = with_rebuild(est)
    return est


def _resolved(opts, geom, p, max_rebuild_error, rebuild):
    """(estimate, options) of ``opts`` on ``geom``, refined in N while the fitted curve is not the
    equilibrium of its kappa at another resolution (:meth:`ShapeSpace.finer`)."""
    est = _checked(opts, geom, p, max_rebuild_error, rebuild)
    finer = getattr(opts, "finer", None)
    while (
        rebuild
        and est.status is Status.NOT_AN_EQUILIBRIUM
        and finer is not None
        and finer() is not None
    ):
        # the fitted curve is not resolved at this N: refine the discretisation, not the smoothing
        coarse, opts = est, finer()
        log.info(
            "infer_stiffness: not resolved at N = %d (%s); refitting at N = %d",
            _segments(coarse),
            coarse.message,
            opts.segments,
        )
        est = _checked(opts, geom, p, max_rebuild_error, rebuild)
        est = replace(
            est,
            message=est.message + f"; refined from N = {_segments(coarse)} "
            f"(not resolved there: {coarse.message})",
        )
        finer = getattr(opts, "finer", None)
    return est, opts


def _segments(est: StiffnessEstimate) -> int:
    """N of the estimate's fitted curve (0 without one)."""
    return 0 if est.curve is None else est.curve.segments


def _fit_floor(est: StiffnessEstimate) -> float:
    """The shape fit's misfit floor in input units (inf without a converged fit)."""
    fit = est.shape_fit
    if fit is None or not fit.success or not np.isfinite(fit.misfit_floor):
        return np.inf
    return float(fit.misfit_floor * est.geometry.normalised.scale)


def _second_smoothing(
    est, opts, pts, pressure, total_pressure, samples, min_width, max_rebuild_error, rebuild
):
    """(estimate, options): ``est`` again on the noise rule's smoothing when GCV followed the noise
    (module docstring), whichever fit lies closer to the data."""
    fit, geom = est.shape_fit, est.geometry
    if fit is None or not fit.success or not fit.misfit_floor > FLOOR_NOISE_RATIO * fit.noise:
        return est, opts
    alt_geom = smooth_margin(pts, smoothing="noise", samples=samples, min_width=min_width)
    inflation = geom.normalised.scale / alt_geom.normalised.scale - 1.0
    if not inflation > LENGTH_INFLATION:
        return est, opts
    p = _check_pressure(pressure, total_pressure, alt_geom.chord)
    alt, alt_opts = _resolved(opts, alt_geom, p, max_rebuild_error, rebuild)
    first, second = _fit_floor(est), _fit_floor(alt)
    keep = (alt.success, -second) > (est.success, -first)
    note = (
        f"GCV's smoothing (window {geom.width:.3g} L) is {inflation:.2%} longer than the noise "
        f"rule's (window {alt_geom.width:.3g} L): misfit floor {first:.3g} against {second:.3g} "
        "(input units) on the noise rule's"
    )
    log.info("infer_stiffness: %s; %s", note, "kept the noise rule's" if keep else "kept GCV's")
    record = SecondSmoothing(inflation, first, second, "noise" if keep else "gcv")
    if keep:
        return replace(
            alt,
            message=alt.message + f"; smoothed again by the noise rule: {note}",
            second_smoothing=record,
            info={**alt.info, "second_smoothing": record.__dict__},
        ), alt_opts
    return replace(
        est, second_smoothing=record, info={**est.info, "second_smoothing": record.__dict__}
    ), opts


def _with_envelope(est: StiffnessEstimate, length: float, solver=None) -> StiffnessEstimate:
    """``est`` with the envelope of its shape fit, in the estimate's frame, as its band."""
    fit = est.shape_fit
    if fit is None or not fit.success:  # a straight margin, or no converged fit to bound
        return est
    env = stiffness_envelope(fit, length=length, solver=solver)
    if est.reversed_fit:
        env = env.reversed()
    lo, hi, ident = env.on(est.s)
    return replace(
        est,
        band=np.vstack([lo, hi]),
        band_kind="envelope",
        identified=ident,
        message=est.message + "; " + env.message,
        envelope=env,
        info={
            **est.info,
            "envelope": env,  # for reading; est.envelope is the field
            "band": {
                "kind": "envelope",
                "length": env.length,
                "misfit_admissible": env.misfit_admissible,
                "success": env.success,
            },
        },
    )


def infer_stiffness(
    points,
    pressure: float = 0.0,
    *,
    method=DEFAULT_METHOD,
    total_pressure: float | None = None,
    smoothing="gcv",
    samples: int = 401,
    rebuild: bool = True,
    max_rebuild_error: float = 0.02,
    band: int | str = "auto",
    seed: int = 0,
    min_width: float | None = None,
    resolution_length: float = RESOLUTION_LENGTH,
    solver: SolverOptions | None = None,
) -> StiffnessEstimate:
    """Infer kappa(s) / (F L^2) from an ordered open margin, and check the answer.

    Parameters
    ----------
    points : array_like, shape (M, 2), or str or path-like
        The open margin, hinge to hinge, in any units and orientation.  s = 0 is
        the first point.  At least 10 points, finite, not self-intersecting.  A path
        is read by :func:`wingopt.imaging.margin.load_margin` (an image or a CSV,
        with the automatic hinge).
    pressure : float
        Blade pressure p L / F (p > 0 pushes outward; p < 0 is tension).
    method : str or options object
        ``"shape"`` (default, :class:`ShapeSpace`), ``"output"`` (:class:`OutputFit`),
        ``"lsq"`` (:class:`MomentLeastSquares`, kappa >= 0 least squares on the moment balance),
        ``"paper"`` (:class:`PaperScheme`) or ``"closed"`` (:class:`ClosedForm`); an
        options object carries that method's own settings.
    total_pressure : float, optional
        Alternatively the total pressure p d / F (the paper's p |r(L)|).
    smoothing : {"gcv", "noise"} or float
        Smoothing rule or width (margin lengths); see :func:`smooth_margin`.  With "gcv" and
        the default method, a GCV smoothing that followed the noise is replaced by the noise
        rule's when its fit lies closer to the data (module docstring; ``second_smoothing``).
    samples : int
        Output grid size n.
    rebuild : bool
        Forward-solve the estimate and check it (``rebuilt``, ``rebuild_error``,
        ``equilibrium_error``, ``success``).  Without it ``success`` only says the
        fit converged.
    max_rebuild_error : float
        The rebuild distance (margin lengths) above which the estimate fails.
    band : "auto", "envelope", "none", 0, "bootstrap" or int
        ``"auto"`` (default): the envelope with the default method, no band with the others.
        0 or ``"none"``: no band.  An int from 2 to ``MAX_REPLICATES``: that many bootstrap
        replicates of the reported estimator (the same method and options;
        ``band_kind="bootstrap"``);
        ``"bootstrap"``: ``DEFAULT_REPLICATES`` of them
        (:mod:`wingopt.inverse.bootstrap`).  ``"envelope"`` (default method only):
        strict bounds on kappa's local harmonic mean over every profile that fits
        (:mod:`wingopt.inverse.envelope`), with ``identified`` -- what the outline
        determines.  Contour-noise bootstraps cannot see the model misfit; the envelope can.
    seed : int
        Bootstrap seed.
    min_width : float, optional
        Floor on the automatic smoothing window (margin lengths).  Default: 0 for
        points, :data:`wingopt.imaging.smoothing.IMAGE_MIN_WIDTH` for an image path (as
        the CLI uses for image outlines).
    resolution_length : float
        The envelope's resolution length l (margin lengths): it bounds kappa averaged
        over stretches of this length.  Shorter stretches give wider bounds.
    solver : SolverOptions, optional
        IPOPT settings of the envelope's extremisations (default
        :data:`wingopt.inverse.envelope.ENVELOPE_SOLVER`); the estimators' own settings are
        their options objects' (``method``).

    Returns
    -------
    StiffnessEstimate

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> est = wingopt.infer_stiffness(np.c_[shape.x, shape.y])
    >>> est.success, est.status.name
    (True, 'SUCCESS')
    >>> inner = (est.s > 0.1) & (est.s < 0.9)
    >>> bool(np.max(np.abs(est.kappa[inner] - k(est.s[inner]))) < 0.02 * np.max(k(est.s)))
    True
    """
    t0 = time.perf_counter()
    opts = method_options(method)
    max_rebuild_error = real("max_rebuild_error", max_rebuild_error, positive=True)
    band = resolve_band(band, opts.name)
    kind, _ = parse_band(band)  # bad input fails before the work
    if kind == "envelope" and opts.name != "shape":
        raise ValueError(
            f"band='envelope' bounds the shape fit of the default method 'shape'; "
            f"method {opts.name!r} has no envelope (use band='bootstrap')"
        )
    if solver is not None and not isinstance(solver, SolverOptions):
        raise TypeError(f"solver must be a SolverOptions, got {type(solver).__name__}")
    resolution_length = real("resolution_length", resolution_length, positive=True)
    if resolution_length > 1.0:
        raise ValueError(
            f"resolution_length must be in (0, 1] margin lengths, got {resolution_length}"
        )
    if isinstance(points, (str, os.PathLike)):
        if not os.path.isfile(points):
            raise ValueError(
                f"points: no file {os.fspath(points)!r} (a str or path is read by "
                "wingopt.imaging.margin.load_margin; otherwise give an (M, 2) array of points)"
            )
        points, source = imaging.margin.load_margin(points)
        if min_width is None:
            min_width = IMAGE_MIN_WIDTH if source["kind"] == "image" else 0.0
    min_width = 0.0 if min_width is None else min_width
    pts = validate_points(points, "points")
    geom = smooth_margin(pts, smoothing=smoothing, samples=samples, min_width=min_width)
    d = geom.chord
    if d <= 1e-6:
        raise ValueError("points: the hinge points coincide after smoothing (zero chord)")
    p = _check_pressure(pressure, total_pressure, d)
    curved = curvature_content(geom.data)
    if curved.straight:
        nan = np.full_like(geom.s, np.nan)
        return StiffnessEstimate(
            geom.s,
            nan,
            opts.name,
            p,
            p * d,
            d,
            geom,
            success=False,
            status=Status.UNDETERMINED,
            message=(
                f"the margin is (nearly) straight: max height {curved.height:.2%} of L, turning "
                f"{np.degrees(curved.turning):.1f} deg; a straight margin says nothing about kappa"
            ),
            max_rebuild_error=max_rebuild_error,
            wall_time=time.perf_counter() - t0,
        )
    first_opts = opts
    est, opts = _resolved(opts, geom, p, max_rebuild_error, rebuild)
    if smoothing == "gcv":
        est, opts = _second_smoothing(
            est,
            first_opts,
            pts,
            pressure,
            total_pressure,
            samples,
            min_width,
            max_rebuild_error,
            rebuild,
        )
    est = _attach_band(
        est,
        band,
        points=pts,
        opts=opts,
        seed=seed,
        resolution_length=resolution_length,
        solver=solver,
    )
    return replace(est, wall_time=time.perf_counter() - t0)
