"""What the numerical reference solvers return: :class:`ReferenceSolution`.

It follows wingopt's result contract (:mod:`wingopt.results.status`): frozen
dataclasses, changed with :func:`dataclasses.replace`, with ``success``, an
enumerated ``status`` (:attr:`Status.SUCCESS` or :attr:`Status.NOT_CONVERGED`),
a ``message`` for people, ``nfev`` and ``wall_time``; it has
``sample(s) -> (x, y, phi)`` and ``parameters`` (a ``guess`` for
:func:`wingopt.references.shoot`).  The closed form's
:class:`~wingopt.references.elliptic.EllipticSolution` follows the same contract.

All quantities are nondimensional: unit length, forces in units of the force
scale (see :meth:`wingopt.Scene.nondimensional`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..results.status import Status

__all__ = ["ReferenceSolution", "status_of"]


def status_of(success: bool) -> Status:
    """The result status for a solve that did (or did not) pass its own check.

    Examples
    --------
    >>> from wingopt.references.solution import status_of
    >>> status_of(True).name, status_of(False).name
    ('SUCCESS', 'NOT_CONVERGED')
    """
    return Status.SUCCESS if success else Status.NOT_CONVERGED


@dataclass(frozen=True)
class ReferenceSolution:
    """Result of a reference solver (scipy-like: a failed solve stays inspectable).

    Attributes
    ----------
    success : bool
        True when the boundary conditions hold to 1e-9 (shooting; 1e-10 for the end
        and junction conditions of :func:`~wingopt.references.shoot_veins`) or the
        solver reported success (``solve_bvp``, Euler search).
    status : Status
        ``Status.SUCCESS`` when ``success``, else ``Status.NOT_CONVERGED`` (the
        reason, e.g. no sign change of ``y(1)`` in the scan, is in ``message``).
    message : str
        Human-readable outcome, with numbers.  Code branches on ``status``.
    method : str
        ``"shoot"``, ``"shoot_veins"``, ``"euler"`` or ``"bvp"``.
    start, end : str
        End conditions, ``"pinned"`` or ``"clamped"`` (the Scene's names).
    s, x, y, phi, kappa_phi_prime : ndarray, shape (n,)
        Nodes in arc length and the solution there; ``kappa_phi_prime`` is the
        bending moment ``kappa phi'``.
    force : float
        Pinching force ``F`` (given, or solved for under displacement control).
    reaction : float
        Vertical end reaction ``lam`` (0 for pinned-pinned).
    chord : float
        ``x(1)``.
    pressure : float
        Blade pressure ``p``.
    phi0 : float
        ``phi(0)``.
    moment0 : float
        ``kappa(0) phi'(0)`` (0 for a pinned start).
    area : float
        Blade area ``1/2 int (cos phi y - sin phi x) ds``.
    energy : float
        Bending energy ``1/2 int kappa phi'^2 ds``.
    residual : float
        Max abs of the boundary-condition residuals at the returned solution.
    first_integral_residual : float
        Max over the nodes of ``|q(s) - m(s)|``, where ``m`` is the first-integral
        moment and ``q`` the moment obtained by integrating the Euler-Lagrange
        equation ``q' = -F sin phi + lam cos phi + p u.(r - c)`` directly (shooting),
        or the solver's own moment (``bvp``, Euler).  NaN when not available.
    nfev : int
        Evaluations of the function the solver drives: shooting residuals (one
        ``solve_ivp`` trajectory each), Euler trajectories (the vectorised scan
        counts as one), or calls of the collocation right-hand side (``bvp``).
    wall_time : float
        Seconds spent in the public call that returned this result
        (:func:`~wingopt.references.shoot_all_pinned`: the whole scan).
    mesh_size : int or None
        ``bvp``: the final collocation mesh, nodes summed over the stiffness
        segments (a good ``nodes`` for a warm restart); None for the others.

    Examples
    --------
    Shooting on the uniform rod at the closed form's force finds the closed form's
    wing; the result checks itself, classifies the shape and restarts another solve:

    >>> import numpy as np
    >>> from wingopt.references import elliptic_uniform, shoot
    >>> exact = elliptic_uniform(np.pi / 2, kappa=0.1)
    >>> ref = shoot(0.1, force=exact.force, n_out=101)
    >>> ref.success, ref.status.name, ref.method, (ref.start, ref.end)
    (True, 'SUCCESS', 'shoot', ('pinned', 'pinned'))
    >>> bool(ref.residual < 1e-9), bool(abs(ref.chord - exact.chord) < 1e-9)
    (True, True)
    >>> ref.is_wing, ref.crossings, ref.reaction               # pinned-pinned: no end reaction
    (True, 0, 0.0)
    >>> x, y, phi = ref.sample(1.0)                       # the far end: (chord, 0), phi = -phi(0)
    >>> round(float(x), 4), bool(abs(y) < 1e-9), round(float(phi), 4)
    (0.4569, True, -1.5708)
    >>> stiffer = shoot(0.1, force=1.5, guess=ref)          # parameters as the start
    >>> stiffer.success, bool(stiffer.phi0 > ref.phi0)
    (True, True)

    Solvers build it with :meth:`from_solution` (the status, the chord, ``phi(0)`` and the
    start moment follow from what they pass) or :meth:`failed`.
    """

    success: bool
    status: Status
    message: str
    method: str
    start: str
    end: str
    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    phi: np.ndarray
    kappa_phi_prime: np.ndarray
    force: float
    reaction: float
    chord: float
    pressure: float
    phi0: float
    moment0: float
    area: float
    energy: float
    residual: float
    first_integral_residual: float = float("nan")
    nfev: int = 0
    wall_time: float = float("nan")
    mesh_size: int | None = None
    _sampler: Callable | None = field(default=None, repr=False, compare=False)

    @classmethod
    def from_solution(
        cls,
        *,
        method: str,
        start: str,
        end: str,
        s: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        phi: np.ndarray,
        kappa_phi_prime: np.ndarray,
        force: float,
        area: float,
        energy: float,
        residual: float,
        success: bool,
        message: str,
        reaction: float = 0.0,
        pressure: float = 0.0,
        chord: float | None = None,
        phi0: float | None = None,
        moment0: float | None = None,
        first_integral_residual: float = float("nan"),
        nfev: int = 0,
        wall_time: float = float("nan"),
        mesh_size: int | None = None,
        sampler: Callable | None = None,
    ) -> ReferenceSolution:
        """A solution from the solver's arrays: ``status`` from ``success`` (:func:`status_of`);
        ``chord``, ``phi0`` and ``moment0`` default to ``x[-1]``, ``phi[0]`` and
        ``kappa_phi_prime[0]`` (pass them where the solver has them more directly).

        Examples
        --------
        >>> import numpy as np
        >>> from wingopt.references import ReferenceSolution
        >>> s = np.linspace(0.0, 1.0, 5)
        >>> rod = ReferenceSolution.from_solution(
        ...     method="shoot", start="pinned", end="pinned", s=s, x=s, y=0 * s, phi=0 * s,
        ...     kappa_phi_prime=0 * s, force=0.5, area=0.0, energy=0.0, residual=0.0,
        ...     success=True, message="the straight rod")
        >>> rod.status.name, rod.chord, rod.phi0, rod.moment0, rod.is_wing
        ('SUCCESS', 1.0, 0.0, 0.0, False)
        """
        return cls(
            success=bool(success),
            status=status_of(success),
            message=message,
            method=method,
            start=start,
            end=end,
            s=s,
            x=x,
            y=y,
            phi=phi,
            kappa_phi_prime=kappa_phi_prime,
            force=force,
            reaction=reaction,
            chord=float(x[-1]) if chord is None else chord,
            pressure=pressure,
            phi0=float(phi[0]) if phi0 is None else phi0,
            moment0=float(kappa_phi_prime[0]) if moment0 is None else moment0,
            area=area,
            energy=energy,
            residual=residual,
            first_integral_residual=first_integral_residual,
            nfev=nfev,
            wall_time=wall_time,
            mesh_size=mesh_size,
            _sampler=sampler,
        )

    @classmethod
    def failed(
        cls,
        *,
        method: str,
        start: str,
        end: str,
        message: str,
        nfev: int = 0,
        wall_time: float = float("nan"),
    ) -> ReferenceSolution:
        """A solve that found no solution: ``NOT_CONVERGED``, no nodes, NaN for every quantity
        (0 for the pressure and the start moment).

        Examples
        --------
        >>> from wingopt.references import ReferenceSolution
        >>> none = ReferenceSolution.failed(method="shoot_veins", start="pinned", end="pinned",
        ...                                 message="no root")
        >>> none.success, none.status.name, none.x.shape, none.force
        (False, 'NOT_CONVERGED', (0,), nan)
        """
        nan = float("nan")
        e = np.zeros(0)
        return cls(
            success=False,
            status=status_of(False),
            message=message,
            method=method,
            start=start,
            end=end,
            s=e,
            x=e,
            y=e,
            phi=e,
            kappa_phi_prime=e,
            force=nan,
            reaction=nan,
            chord=nan,
            pressure=0.0,
            phi0=nan,
            moment0=0.0,
            area=nan,
            energy=nan,
            residual=nan,
            nfev=nfev,
            wall_time=wall_time,
        )

    def sample(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, y, phi)`` at arc lengths ``s`` (any shape, in [0, 1]), each of the shape of ``s``.

        Uses the integrator's dense output (shooting), the collocation
        interpolant (``bvp``) or linear interpolation (Euler).
        """
        s = np.asarray(s, dtype=float)
        if self._sampler is None:
            flat = s.ravel()
            out = [np.interp(flat, self.s, v).reshape(s.shape) for v in (self.x, self.y, self.phi)]
            return out[0], out[1], out[2]
        return self._sampler(s)

    @property
    def parameters(self) -> dict:
        """Shooting parameters of this solution, usable as ``guess`` for :func:`shoot`."""
        return {
            "phi0": self.phi0,
            "moment": self.moment0,
            "force": self.force,
            "reaction": self.reaction,
            "chord": self.chord,
        }

    @property
    def is_wing(self) -> bool:
        """True for a first-mode wing: ``0 < phi0 < pi`` and the margin above the chord."""
        inner = self.y[1:-1]
        return bool(
            0.0 < self.phi0 < np.pi and inner.size and np.all(inner > -1e-10) and inner.max() > 1e-8
        )

    @property
    def crossings(self) -> int:
        """Number of interior sign changes of ``y`` (0 for a wing)."""
        inner = self.y[1:-1]
        sig = np.sign(inner[np.abs(inner) > 1e-10])
        return int(np.count_nonzero(np.diff(sig)))
