"""Synthetic margins from the independent shooting reference, for round trips and studies.

- :func:`synthetic_margin`: the margin of a given kappa(s), by shooting;
- :func:`random_stiffness`: a random smooth kappa(s), with no junction anywhere in it;
- :func:`random_wing_margin`: a random smooth wing-like kappa (:func:`random_stiffness`) with a
  stable wing, and its margin;
- :func:`observed`: a margin as a measurement sees it (noise, rotation, scale, traversal direction);
- :func:`synthetic_profiles`: wings with no vein effect, inferred like real ones, as
  :class:`~wingopt.studies.wing_profile.WingProfile` data for the junction test (junctions at
  :data:`DROSOPHILA_TEMPLATE`).

:func:`random_stiffness`, :func:`synthetic_profiles` and :data:`DROSOPHILA_TEMPLATE` are
re-exported by :mod:`wingopt.studies.alignment`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from wingopt.forward import solve
from wingopt.imaging.polyline import validate_points
from wingopt.inverse.infer import infer_stiffness
from wingopt.model import Scene, Stiffness
from wingopt.references import shoot, shoot_all_pinned
from wingopt.studies.wing_profile import WingProfile

__all__ = [
    "synthetic_margin",
    "random_wing_margin",
    "observed",
    "Observation",
    "DROSOPHILA_TEMPLATE",
    "random_stiffness",
    "synthetic_profiles",
]

log = logging.getLogger(__name__)


def synthetic_margin(
    kappa, *, pressure: float = 0.0, points: int = 1000, phi0_guess=None, rtol: float = 1e-10
):
    """A margin shape from the independent shooting reference (F = 1, pinned-pinned).

    Uses :func:`wingopt.references.shoot` (solve_ivp on the first-integral form,
    shooting on ``phi(0)``, and on the chord when p != 0).  Without
    ``phi0_guess`` the wing root (above the chord) with the smallest ``phi(0)``
    in (0, pi) is taken.

    Parameters
    ----------
    kappa : callable
        Vectorised ``s -> kappa(s)`` on [0, 1] (e.g. a :class:`wingopt.Stiffness`).
    pressure : float
        p L / F.
    points : int
        Number of output points M.

    Returns
    -------
    xy : ndarray, shape (M, 2)
        Points at uniform arc length, from (0, 0) to (d, 0).
    phi0 : float
        The shooting angle.

    Examples
    --------
    The margin's chord against the project's own solver (an independent path):

    >>> import wingopt
    >>> from wingopt.studies import synthetic_margin
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> xy, phi0 = synthetic_margin(k, points=200, phi0_guess=1.6, rtol=1e-8)
    >>> xy.shape, round(phi0, 4)
    ((200, 2), 1.5946)
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k), tolerance=1e-8)
    >>> print(f"{xy[-1, 0]:.6f} {shape.chord:.6f}")
    0.262086 0.262086
    """
    if phi0_guess is None:
        wings = [
            r
            for r in shoot_all_pinned(kappa, 1.0, rtol=rtol, atol=rtol * 1e-2)
            if r.success and 0 < r.phi0 < np.pi and r.is_wing
        ]
        if not wings:
            raise ValueError("kappa: no wing-shaped equilibrium found by the phi(0) scan")
        phi0_guess = min(r.phi0 for r in wings)
    ref = shoot(
        kappa,
        force=1.0,
        pressure=pressure,
        guess={"phi0": phi0_guess},
        rtol=rtol,
        atol=rtol * 1e-2,
        phi0_hint=phi0_guess,
    )
    if not ref.success:
        raise ValueError(f"pressure: shooting with p = {pressure} did not converge ({ref.message})")
    ss = np.linspace(0, 1, int(points))
    x, y, _ = ref.sample(ss)
    xy = np.column_stack([x, y])
    xy[0] = 0.0
    return xy, float(ref.phi0)


def random_wing_margin(
    rng,
    *,
    points: int = 1000,
    tries: int = 50,
    base: float = 0.05,
    amplitude: float = 0.5,
    modes: int = 6,
):
    """A random smooth wing-like kappa and its margin from the shooting reference.

    kappa is :func:`random_stiffness` (``base``, ``amplitude``,
    ``modes``).  It is kept when :func:`wingopt.solve` finds a stable wing under load control
    (p = 0); the margin is then shot by :func:`synthetic_margin` from that wing's phi(0) (the
    solve picks the root, the independent integrator makes the shape) and kept if it does not
    cross itself.  Otherwise kappa is drawn again, at most ``tries`` times.

    Returns
    -------
    kappa : Stiffness
    xy : ndarray, shape (points, 2)
        The margin at uniform arc length, L = 1, from (0, 0) to (d, 0).
    """
    if not isinstance(tries, (int, np.integer)) or tries < 1:
        raise ValueError(f"tries must be a positive int, got {tries!r}")
    for k in range(int(tries)):
        kf = random_stiffness(rng, base=base, amplitude=amplitude, modes=modes)
        shape = solve(Scene(stiffness=kf))
        if not shape.success or shape.branch != "wing":
            log.debug("random_wing_margin: draw %d has no stable wing (%s)", k, shape.status.name)
            continue
        phi0 = float(np.arctan2(shape.y[1] - shape.y[0], shape.x[1] - shape.x[0]))
        try:
            xy, _ = synthetic_margin(kf, points=points, phi0_guess=phi0)
            validate_points(xy, "xy")
        except ValueError as exc:
            log.debug("random_wing_margin: draw %d: %s", k, exc)
            continue
        return kf, xy
    raise ValueError(
        f"tries: no stable, non-crossing wing in {tries} draws of random_stiffness"
        f" (base={base}, amplitude={amplitude}, modes={modes})"
    )


@dataclass(frozen=True)
class Observation:
    """A synthetic margin as measured: ``points`` and what was done to it.

    ``reversed`` margins run from the posterior hinge, so the truth at the estimate's
    s is kappa(1 - s).
    """

    points: np.ndarray
    noise: float
    angle: float
    scale: float
    reversed: bool

    def truth_frame(self, s) -> np.ndarray:
        """Arc positions on the truth's s of the estimate's ``s``."""
        s = np.asarray(s, float)
        return 1.0 - s if self.reversed else s


def observed(xy, rng, *, noise=(1e-4, 1e-3), scale=(10.0, 500.0), reverse=None) -> Observation:
    """``xy`` (L = 1) with Gaussian noise, a random rotation, scale and traversal direction.

    Parameters
    ----------
    xy : array_like, shape (M, 2)
    rng : numpy Generator
    noise : float or (lo, hi)
        Noise per coordinate in margin lengths; a pair draws it log-uniformly in [lo, hi].
    scale : float or (lo, hi)
        Units per margin length; a pair draws it uniformly.
    reverse : bool, optional
        Traverse from the other hinge; default a fair coin.
    """
    xy = validate_points(xy, "xy")
    if np.ndim(noise) == 0:
        sigma = float(noise)
    else:
        lo, hi = (float(v) for v in noise)
        sigma = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
    if not (np.isfinite(sigma) and sigma >= 0):
        raise ValueError(f"noise must be >= 0 margin lengths, got {noise!r}")
    sc = float(scale) if np.ndim(scale) == 0 else float(rng.uniform(*scale))
    if not (np.isfinite(sc) and sc > 0):
        raise ValueError(f"scale must be > 0, got {scale!r}")
    a = float(rng.uniform(0.0, 2.0 * np.pi))
    flip = bool(rng.random() < 0.5) if reverse is None else bool(reverse)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    pts = sc * (xy + sigma * rng.standard_normal(xy.shape)) @ R.T
    return Observation(pts[::-1].copy() if flip else pts, sigma, a, sc, flip)


#: Junction positions (s/L) of a typical shared Drosophila wing, L2 to L5 (landmarks 4, 3, 2, 1):
#: the spacing synthetic wings get (their placement is random in
#: :func:`~wingopt.studies.alignment.calibrate`).
DROSOPHILA_TEMPLATE = {4: 0.41, 3: 0.56, 2: 0.62, 1: 0.83}


def random_stiffness(rng, *, base: float = 0.05, amplitude: float = 0.5, modes: int = 6):
    """A random smooth stiffness: log kappa = log(base) + a random cosine/sine series in s
    (``modes`` terms, coefficients N(0, amplitude / k)); no junction anywhere in it.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.studies.alignment import random_stiffness
    >>> kappa = random_stiffness(np.random.default_rng(0))
    >>> kappa.name, bool(np.all(kappa(np.linspace(0, 1, 101)) > 0))
    ('random smooth', True)
    >>> flat = random_stiffness(np.random.default_rng(0), base=0.05, amplitude=0.0)
    >>> flat(np.array([0.2, 0.7])).tolist()                  # no amplitude: kappa is the base
    [0.05, 0.05]
    """
    k = np.arange(1, int(modes) + 1)
    a = rng.normal(0.0, amplitude / k)
    b = rng.normal(0.0, amplitude / k)
    lb = np.log(base)

    def f(s):
        s = np.asarray(s, float)[..., None]
        return np.exp(lb + np.sum(a * np.cos(k * np.pi * s) + b * np.sin(k * np.pi * s), axis=-1))

    return Stiffness.from_function(f, name="random smooth")


def synthetic_profiles(
    n: int,
    *,
    seed=0,
    noise: float = 1e-3,
    points: int = 800,
    min_width: float = 0.08,
    template=None,
    tries: int = 6,
    amplitude: float = 1.0,
    modes: int = 16,
    envelope: bool = True,
):
    """``n`` synthetic wings with no vein effect, inferred like real ones.

    Each wing: :func:`random_stiffness` (``amplitude``, ``modes``), its stable wing equilibrium
    under load control by :func:`wingopt.solve` (default tolerance), ``points`` margin points at
    uniform arc length with Gaussian noise of ``noise`` margin lengths per coordinate, then
    :func:`~wingopt.infer_stiffness` (``min_width`` smoothing floor, as for images; with
    ``envelope`` its envelope band, whose ``identified`` mask the profile uses, as for real
    wings; without it the stand-in rule).  Profiles
    without a stable wing, and inputs the inference rejects or fails, are drawn again (at most
    ``tries`` times per wing; logged).

    Returns
    -------
    list of (WingProfile, StiffnessEstimate, Stiffness)
        Junction positions from ``template`` (default :data:`DROSOPHILA_TEMPLATE`).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.studies.alignment import synthetic_profiles
    >>> [(wing, est, kappa)] = synthetic_profiles(1, points=200, modes=4, amplitude=0.5, envelope=False)
    >>> est.success, wing.landmarks, wing.positions.tolist()
    (True, (4, 3, 2, 1), [0.41, 0.56, 0.62, 0.83])
    >>> wing.rule.startswith("stand-in"), bool(np.isfinite(wing.log_kappa[wing.identified]).all())
    (True, True)
    """
    rng = np.random.default_rng(seed)
    tpl = dict(DROSOPHILA_TEMPLATE if template is None else template)
    out = []
    for i in range(int(n)):
        for _ in range(int(tries)):
            kf = random_stiffness(rng, amplitude=amplitude, modes=modes)
            shape = solve(Scene(stiffness=kf))
            if not shape.success or shape.branch != "wing":
                log.info(
                    "synthetic wing %d: no stable wing (%s); drawn again", i, shape.status.name
                )
                continue
            x, y = np.asarray(shape.x, float), np.asarray(shape.y, float)
            arc = np.r_[0.0, np.cumsum(np.hypot(np.diff(x), np.diff(y)))]
            u = np.linspace(0.0, arc[-1], int(points))
            xy = np.column_stack([np.interp(u, arc, x), np.interp(u, arc, y)]) / arc[-1]
            pts = xy + noise * rng.standard_normal(xy.shape)
            try:
                est = infer_stiffness(pts, min_width=min_width, band="envelope" if envelope else 0)
            except ValueError as exc:  # e.g. a looped margin
                log.info("synthetic wing %d: %s; drawn again", i, exc)
                continue
            if not est.success:
                log.info("synthetic wing %d: %s (%s); drawn again", i, est.status.name, est.message)
                continue
            out.append(
                (
                    WingProfile.from_estimate(
                        est, list(tpl.values()), list(tpl.keys()), name=f"synthetic {i}"
                    ),
                    est,
                    kf,
                )
            )
            break
    return out
