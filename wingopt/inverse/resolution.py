"""A fitted kappa at another resolution: its equilibrium near the fit, polished by Newton.

A shape fit (:mod:`wingopt.inverse.fit`) is an exact discrete equilibrium of its kappa at its
own N.  Whether it is the equilibrium of the *continuum* kappa is checked at another
resolution M (default 2N): the joint values are resampled (pchip in log kappa,
:func:`resample_kappa`), the equilibrium near the fit's angles is found by the solvers' one
entry point for it (:func:`wingopt.solvers.polish`, Newton on the first integral:
:func:`equilibrium`), and its distance to the fit (:func:`resolution_check`) or to
the data (:func:`rebuild_distance`, stable equilibria only) says how well it is resolved.

A *fit-like* object has ``s`` and ``kappa`` (N-1,) at the joints j/N, ``theta`` (N,),
``xy`` (N+1, 2) and ``pressure``: a :class:`~wingopt.inverse.fit.ShapeFit`, for one.
"""

from __future__ import annotations

import numpy as np

from wingopt._lazy import LazyModule
from wingopt.discretisation.kinematics import ModelSpec, Parameters
from wingopt.discretisation.midpoint import joint_stiffness, pack
from wingopt.forward.assemble import model_spec
from wingopt.model import Scene, Stiffness
from wingopt.results.shape import hausdorff
from wingopt.solvers import polish

__all__ = ["full_profile", "resample_kappa", "equilibrium", "resolution_check", "rebuild_distance"]

#: Loaded on first use (``import wingopt`` does not need it).
interpolate = LazyModule("scipy.interpolate")


def full_profile(s, kappa):
    """Joint samples (s_j, kappa_j), j = 1..N-1, extended to s = 0 and 1 by their end values: (s, kappa).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.inverse.resolution import full_profile
    >>> s, k = full_profile(np.array([0.25, 0.5, 0.75]), np.array([1.0, 2.0, 3.0]))
    >>> s.tolist(), k.tolist()
    ([0.0, 0.25, 0.5, 0.75, 1.0], [1.0, 1.0, 2.0, 3.0, 3.0])
    """
    return np.r_[0.0, s, 1.0], np.r_[kappa[0], kappa, kappa[-1]]


def resample_kappa(s, kappa, M):
    """Joint values at j/M (j = 1..M-1) of the profile through the joint samples (pchip in log kappa).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.inverse.resolution import resample_kappa
    >>> s = np.arange(1, 10) / 10
    >>> resample_kappa(s, np.exp(s), 4).round(4)                    # exp(s) at 1/4, 1/2, 3/4
    array([1.284 , 1.6487, 2.117 ])
    """
    sj = np.arange(1, M) / M
    f = interpolate.PchipInterpolator(s, np.log(kappa), extrapolate=True)
    return np.exp(f(sj))


def equilibrium(kappa_j, theta0, pressure=0.0):
    """The discrete pinned-pinned equilibrium of joint stiffnesses ``kappa_j`` near ``theta0``.

    The solvers' entry point for the equilibrium near a start (:func:`wingopt.solvers.polish`:
    Newton on the first integral, O(M) per step, any p): a root-finder, not a minimiser, so it
    finds the equilibrium near the start whether or not it is stable.

    Parameters
    ----------
    kappa_j : ndarray, shape (M-1,)
        kappa at the joints j/M, j = 1..M-1 (F = 1, L = 1).
    theta0 : ndarray, shape (M,)
        Starting segment angles.
    pressure : float
        p L / F.

    Returns
    -------
    raw : RawSolution
        Its ``success`` says whether Newton converged; ``theta``, ``x``, ``y`` the equilibrium.

    Examples
    --------
    The uniform kappa whose elastica has the chord 0.5
    (:func:`~wingopt.inverse.fit_problem.uniform_kappa_for_chord`), from a rough arch:

    >>> import numpy as np
    >>> from wingopt.inverse.fit_problem import uniform_kappa_for_chord
    >>> from wingopt.inverse.resolution import equilibrium
    >>> M = 40
    >>> raw = equilibrium(np.full(M - 1, uniform_kappa_for_chord(0.5)), 2 * np.cos(np.pi * (np.arange(M) + 0.5) / M))
    >>> raw.success, round(float(raw.x[-1]), 2), abs(float(raw.y[-1])) < 1e-12
    (True, 0.5, True)
    """
    th0 = np.asarray(theta0, float)
    M = th0.size
    kj = np.asarray(kappa_j, float)
    ends = np.r_[kj[0], kj, kj[-1]]  # end values: unused with pinned ends
    spec = ModelSpec(
        segments=M, pressure=bool(pressure), formulation="lifted" if pressure else "angles"
    )
    return polish(
        [spec], [th0], [Parameters.pack(ends, 1.0, float(pressure), None, None, None)], check=False
    ).raws[0]


def resolution_check(fit, M=None):
    """Equilibrium of the fitted kappa at another resolution M (default 2N), by Newton from the fit.

    ``fit`` is fit-like (module docstring).  Returns (max node distance to the fitted curve at
    equal arc length, converged, nodes (M+1, 2)).

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.fit import fit_shape
    >>> from wingopt.inverse.resolution import resolution_check
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> fit = fit_shape(np.c_[shape.x, shape.y], segments=40)
    >>> dist, ok, xy = resolution_check(fit)
    >>> ok, xy.shape, bool(dist < 0.01)
    (True, (81, 2), True)
    """
    N = fit.theta.size
    M = 2 * N if M is None else int(M)
    kj = resample_kappa(fit.s, fit.kappa, M)
    th0 = np.interp((np.arange(M) + 0.5) / M, (np.arange(N) + 0.5) / N, fit.theta)
    raw = equilibrium(kj, th0, fit.pressure)
    xyM = np.column_stack([raw.x, raw.y])
    sN = np.linspace(0, 1, N + 1)
    sM = np.linspace(0, 1, M + 1)
    ref = np.column_stack([np.interp(sM, sN, fit.xy[:, 0]), np.interp(sM, sN, fit.xy[:, 1])])
    dist = float(np.max(np.hypot(*(xyM - ref).T)))
    return dist, bool(raw.success), xyM


def rebuild_distance(fit, d):
    """Largest distance to the data ``d`` of the kappa's equilibrium at 2N near the fit; inf if none or unstable.

    The same scene as the rebuild (pchip through the joint values, cell averages at 2N).
    For p = 0 the equilibrium is polished by :func:`wingopt.solvers.polish` and must be
    stable (a saddle would not be the rebuild); for p != 0 by :func:`equilibrium` (stability
    not tested).  ``fit`` is
    fit-like (module docstring), ``d`` (n, 2) the data in the fit's frame.

    Examples
    --------
    >>> import numpy as np, wingopt
    >>> from wingopt.inverse.fit import fit_shape
    >>> from wingopt.inverse.resolution import rebuild_distance
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 200)
    >>> fit = fit_shape(np.c_[shape.x, shape.y], segments=40)
    >>> bool(rebuild_distance(fit, fit.data) < 0.01)
    True
    """
    N = fit.theta.size
    M = 2 * N
    if fit.pressure != 0.0:
        _, ok, xyM = resolution_check(fit, M)
        return hausdorff(xyM, d) if ok else np.inf
    th0 = np.interp((np.arange(M) + 0.5) / M, (np.arange(N) + 0.5) / N, fit.theta)
    sf, kf = full_profile(fit.s, fit.kappa)
    nd = Scene(stiffness=Stiffness.from_samples(sf, kf, kind="pchip"), force=1.0).nondimensional()
    eq = polish([model_spec(nd, M)], [th0], [pack(nd, joint_stiffness(nd, M))])
    if not eq.success or eq.unstable_directions(0) != 0:
        return np.inf
    raw = eq.raws[0]
    return hausdorff(np.column_stack([raw.x, raw.y]), d)
