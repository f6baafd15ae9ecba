"""The result of an inference, :class:`StiffnessEstimate`, and its own check (the rebuild).

:func:`with_rebuild` forward-solves the returned kappa on the fitted branch at another
resolution and sets ``success``, ``status`` and ``message`` from what it finds: the
fitted curve must be an equilibrium of its kappa (``equilibrium_error``) and the rebuilt
margin must lie within ``max_rebuild_error`` of the data (``rebuild_error``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np

from wingopt.forward.branches import equilibria
from wingopt.forward.solve import solve
from wingopt.imaging.smoothing import SmoothMargin
from wingopt.model.scene import Scene
from wingopt.model.stiffness import Stiffness
from wingopt.results.shape import hausdorff
from wingopt.results.status import Status

__all__ = [
    "StiffnessEstimate",
    "FittedCurve",
    "SecondSmoothing",
    "BAND_KINDS",
    "EQUILIBRIUM_FRACTION",
    "positive_kappa",
    "rebuild_scene",
    "with_rebuild",
]

log = logging.getLogger(__name__)

#: What ``StiffnessEstimate.band`` can be (``band_kind``): None when no band is attached.
BAND_KINDS = ("bootstrap", "envelope")


@dataclass(frozen=True)
class FittedCurve:
    """The equilibrium a curve-fitting estimator fitted, in the estimate's frame (normalised units).

    Attributes
    ----------
    theta : ndarray (N,)          segment angles of the fitted curve (they select the rebuild's branch)
    nodes : ndarray (N+1, 2) or None   its nodes (the shape method; None where only angles are fitted)
    s_joints, kappa_joints : ndarray or None   kappa at the fit's joints, extended to s = 0 and 1
                                  (the rebuild interpolates these, not the output grid)
    anchor : ndarray (2,)         where the rebuild is placed: the fit's first node

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.inverse.estimate import FittedCurve
    >>> c = FittedCurve(theta=np.array([0.3, -0.3]))
    >>> c.segments, c.anchor.tolist(), c.nodes is None
    (2, [0.0, 0.0], True)
    """

    theta: np.ndarray
    nodes: np.ndarray | None = None
    s_joints: np.ndarray | None = None
    kappa_joints: np.ndarray | None = None
    anchor: np.ndarray = field(default_factory=lambda: np.zeros(2))

    @property
    def segments(self) -> int:
        """N, the fitted curve's segments."""
        return int(np.asarray(self.theta).size)


@dataclass(frozen=True)
class SecondSmoothing:
    """The record of a second smoothing by the noise rule (:mod:`wingopt.inverse.infer`).

    Attributes
    ----------
    length_inflation : float   how much longer GCV's smoothed curve is than the noise rule's
    misfit_floor_gcv, misfit_floor_noise : float   the fits' misfit floors (input units)
    kept : str                 ``"noise"`` or ``"gcv"``: the smoothing whose estimate is reported

    Examples
    --------
    >>> from wingopt.inverse.estimate import SecondSmoothing
    >>> SecondSmoothing(0.012, 3e-3, 1e-3, "noise").kept
    'noise'
    """

    length_inflation: float
    misfit_floor_gcv: float
    misfit_floor_noise: float
    kept: str


@dataclass(frozen=True)
class StiffnessEstimate:
    """An inferred stiffness profile, with its own quality check.

    ``success`` is True only when the estimate passes its checks: the fit
    converged, the data determine kappa (the margin is curved), the forward
    solve of the returned kappa at another resolution is the fitted equilibrium
    (``equilibrium_error``), and that rebuilt margin lies within
    ``max_rebuild_error`` of the input (``rebuild_error``).  Otherwise
    ``status`` names the first check that failed and ``message`` says why.

    Attributes
    ----------
    s : ndarray, shape (n,)
        Arc length in [0, 1] from the first input point.
    kappa : ndarray, shape (n,)
        kappa / (F L^2); all NaN when the data cannot determine it.
    method : str
    pressure : float
        p L / F used.
    total_pressure : float
        p d (the paper's p |r(L)| / F).
    chord : float
        d / L of the smoothed data.
    geometry : SmoothMargin
        The smoothed data used.
    success : bool
    status : Status
        ``SUCCESS``, ``UNSTABLE_FIT`` (a good rebuild on a saddle of its own
        kappa; success stays True and the branch is reported), or the failure:
        ``UNDETERMINED``, ``FIT_NOT_CONVERGED``, ``NOT_AN_EQUILIBRIUM``, ``REBUILD_MISS``.
    message : str
    rebuilt : ndarray, shape (K, 2) or None
        Forward solution of ``kappa`` (the project's solver, on the fitted branch) in the
        input's coordinates.
    rebuilt_normalised : ndarray, shape (K, 2) or None
        The same in normalised coordinates.
    rebuild_error : float
        Symmetric Hausdorff distance between rebuilt and input margins, in margin lengths.
    equilibrium_error : float
        Largest distance between the fitted curve and the forward solution of the
        returned kappa at another resolution, in margin lengths (nan where the method
        fits no curve).
    max_rebuild_error : float
        The allowed rebuild distance used for ``success``.
    branch : str or None
        Branch label of the rebuilt equilibrium (``"wing"`` for a margin on one side).
    stable : bool or None
        Stability of the rebuilt equilibrium under load control (reduced Hessian).
    band : ndarray, shape (2, n) or None
        Lower and upper band on kappa, if computed (what it is: ``band_kind``).
    band_kind : str or None
        ``"bootstrap"``: pointwise quantiles of the *reported* estimator (the same
        method and options) re-run on resampled contour noise
        (:func:`wingopt.inverse.bootstrap.stiffness_band`); ``"envelope"``: strict bounds on
        the local harmonic mean of kappa over every profile that fits, on stretches of the
        stated resolution length (:mod:`wingopt.inverse.envelope`; each s takes its
        stretch's bounds; ``envelope`` is the :class:`~wingopt.inverse.envelope.Envelope`);
        None when no band is attached.
    identified : ndarray of bool, shape (n,), or None
        With an envelope: where it is narrower than one decade and off the cap and the
        floor -- where the outline determines kappa at the envelope's resolution.
    residual : float
        RMS moment residual ``kappa phi' - N`` over s (units of F L).
    nit : int
        Solver iterations of the fit.
    wall_time : float
        Seconds for the whole estimate.
    curve : FittedCurve or None
        The equilibrium the method fitted (shape and output methods), from which the rebuild
        starts and on which the vein fits are posed.
    shape_fit : ShapeFit or None
        The shape method's fit (:class:`wingopt.inverse.fit.ShapeFit`, in its own frame), which
        the envelope bounds.
    reversed_fit : bool
        The shape fit ran over the margin traversed the other way round (its s is 1 - s).
    envelope : Envelope or None
        With ``band_kind == "envelope"``: the :class:`~wingopt.inverse.envelope.Envelope`, in
        the estimate's frame.
    second_smoothing : SecondSmoothing or None
        Set when the margin was smoothed again by the noise rule (:mod:`wingopt.inverse.infer`).
    info : dict
        Method-specific details, for reading (no layer takes its input from it).

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> est = wingopt.infer_stiffness(np.c_[shape.x, shape.y], method="lsq")
    >>> est.success, est.status.name, est.method, est.kappa.shape, est.branch
    (True, 'SUCCESS', 'lsq', (401,), 'wing')
    >>> mid = (est.s > 0.1) & (est.s < 0.9)
    >>> bool(np.max(np.abs(est.kappa[mid] / k(est.s[mid]) - 1)) < 0.01), bool(est.rebuild_error < 1e-3)
    (True, True)
    """

    s: np.ndarray
    kappa: np.ndarray
    method: str
    pressure: float
    total_pressure: float
    chord: float
    geometry: SmoothMargin
    success: bool = False
    status: Status = Status.FIT_NOT_CONVERGED
    message: str = ""
    rebuilt: np.ndarray | None = None
    rebuilt_normalised: np.ndarray | None = None
    rebuild_error: float = float("nan")
    equilibrium_error: float = float("nan")
    max_rebuild_error: float = 0.02
    branch: str | None = None
    stable: bool | None = None
    band: np.ndarray | None = None
    band_kind: str | None = None
    identified: np.ndarray | None = None
    residual: float = float("nan")
    nit: int = 0
    wall_time: float = float("nan")
    curve: FittedCurve | None = field(default=None, repr=False, compare=False)
    shape_fit: object = field(default=None, repr=False, compare=False)
    reversed_fit: bool = False
    envelope: object = field(default=None, repr=False, compare=False)
    second_smoothing: SecondSmoothing | None = None
    info: dict = field(default_factory=dict, compare=False)

    @property
    def length(self) -> float:
        """Margin length in the input's units."""
        return self.geometry.normalised.scale

    def kappa_in_input_units(self) -> np.ndarray:
        """kappa / F in the input's length units squared (e.g. px^2), shape (n,)."""
        return self.kappa * self.length**2

    def stiffness(self, floor: float = 1e-4):
        """The estimate as a :class:`wingopt.Stiffness` on [0, 1] (positive part, floored)."""
        if not np.any(np.isfinite(self.kappa)):
            raise ValueError(f"this estimate has no kappa ({self.status.name}: {self.message})")
        k = positive_kappa(self.kappa, floor)
        return Stiffness.from_samples(self.s, k, kind="pchip", name=f"inferred ({self.method})")


def positive_kappa(kappa, floor: float = 1e-4) -> np.ndarray:
    """Positive part of kappa for a forward solve: non-finite values -> the largest finite
    value, values below ``floor * median(positive values)`` -> that floor."""
    k = np.asarray(kappa, dtype=float)
    fin = k[np.isfinite(k)]
    pos = fin[fin > 0]
    scale = float(np.median(pos)) if pos.size else 1.0
    top = float(fin.max()) if fin.size and fin.max() > 0 else scale
    out = np.where(np.isfinite(k), k, top)
    return np.maximum(out, floor * scale)


#: The forward solution of the returned kappa at twice the resolution must lie within this
#: fraction of ``max_rebuild_error`` of the fitted curve: closer to the fit than half the
#: allowed distance to the data, so that a passing rebuild is not an accident of resolution.
EQUILIBRIUM_FRACTION = 0.5


def rebuild_scene(est: StiffnessEstimate):
    """The scene of the estimate: its kappa (pchip through the joint values), F = 1, p."""
    c = est.curve
    if c is not None and c.kappa_joints is not None:
        s, k = c.s_joints, c.kappa_joints
    else:
        s, k = est.s, positive_kappa(est.kappa)
    stiffness = Stiffness.from_samples(s, k, kind="pchip", name=f"inferred ({est.method})")
    return Scene(stiffness=stiffness, force=1.0, pressure=est.pressure)


def with_rebuild(est: StiffnessEstimate) -> StiffnessEstimate:
    """Forward-solve the estimate on its fitted branch at another resolution and judge it."""
    geom = est.geometry
    c = est.curve
    fitted = None if c is None else c.nodes
    theta = None if c is None else c.theta
    if theta is not None:  # the fitted equilibrium selects the branch
        sf = (np.arange(theta.size) + 0.5) / theta.size
        segments = 2 * theta.size
    else:
        sf, theta, segments = geom.s, geom.phi, 400
    guess = lambda q: np.interp(q, sf, theta)  # noqa: E731
    scene = rebuild_scene(est)
    shape = solve(scene, segments, initial=guess)
    if not shape.success:
        log.info(
            "rebuild: warm start failed (%s); using the default branch search", shape.solver_status
        )
        shape = solve(scene, segments)
    # placed like the fit: at its first node (the anterior hinge, or where a fit of the
    # reversed margin put it; the model is translation invariant)
    xy = shape.points + (np.zeros(2) if c is None else np.asarray(c.anchor, float))
    err = hausdorff(xy, geom.data)
    eq_err = float("nan")
    if fitted is not None:
        eq_err = hausdorff(xy, fitted)
    out = replace(
        est,
        rebuilt=geom.normalised.to_input(xy),
        rebuilt_normalised=xy,
        rebuild_error=err,
        equilibrium_error=eq_err,
        branch=shape.branch,
        stable=shape.stable,
    )
    where = f"rebuild {err:.2%} of L from the data (allowed {est.max_rebuild_error:.2%})"
    if not shape.success:
        return replace(
            out,
            success=False,
            status=Status.NOT_AN_EQUILIBRIUM,
            message=f"the forward solve of the returned kappa failed ({shape.message}); {where}",
        )
    eq_tol = EQUILIBRIUM_FRACTION * est.max_rebuild_error
    if np.isfinite(eq_err) and eq_err > eq_tol:
        return replace(
            out,
            success=False,
            status=Status.NOT_AN_EQUILIBRIUM,
            message=(
                f"the fitted margin is not an equilibrium of the returned kappa at "
                f"{segments} segments: the forward solve lies {eq_err:.2%} of L away "
                f"(allowed {eq_tol:.2%}), on the {shape.branch} branch; {where}"
            ),
        )
    if not err <= est.max_rebuild_error:
        return replace(
            out,
            success=False,
            status=Status.REBUILD_MISS,
            message=f"{where}: a miss ({shape.branch} branch, {_stability(shape.stable)})",
        )
    others = _other_stable_wings(scene, shape, segments, eq_tol)
    out = replace(out, info={**out.info, "other_stable_wings": others})
    if shape.stable is False:
        return replace(
            out,
            success=True,
            status=Status.UNSTABLE_FIT,
            message=(
                f"{where}; the fitted equilibrium is a saddle of its own kappa "
                f"({shape.unstable_directions} unstable direction(s)) on the {shape.branch} branch"
                + (
                    f"; its kappa has {len(others)} stable wing(s) elsewhere, the nearest "
                    f"{min(others):.1%} of L away"
                    if others
                    else ""
                )
            ),
        )
    which = (
        "the only stable wing of the returned kappa"
        if not others
        else f"one of {len(others) + 1} stable wings of the returned kappa (the others "
        f"{', '.join(f'{d:.1%}' for d in others)} of L away)"
    )
    return replace(
        out,
        success=True,
        status=Status.SUCCESS,
        message=f"{where}; {which}"
        if shape.stable
        else f"{where}; {_stability(shape.stable)} {shape.branch} equilibrium of the returned kappa",
    )


def _other_stable_wings(scene, shape, segments, tol):
    """Distances (margin lengths) from ``shape`` to the other stable wings of its scene.

    For the pinned p = 0 model :func:`wingopt.equilibria` enumerates every equilibrium
    exactly (about 0.07 s at 400 segments), so the result can say whether the rebuild is
    *the* stable wing of its kappa; for pressure scenes the enumeration is a chord sweep
    that can miss branches, and the list is only what it found.
    """
    try:
        found = equilibria(scene, segments=segments)
    except (ValueError, RuntimeError) as exc:  # report, do not fail the estimate
        log.info("equilibria of the rebuilt kappa failed: %s", exc)
        return []
    dists = [
        hausdorff(sh.points, shape.points)
        for sh in found
        if sh.branch == "wing" and sh.stable and sh.success
    ]
    return sorted(d for d in dists if d > tol)


def _stability(stable) -> str:
    return {True: "stable", False: "unstable", None: "stability not assessed"}[stable]
