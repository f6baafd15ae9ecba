"""Shared pieces of the reference solvers: input checks, the stiffness wrapper, root scans.

Nothing here solves anything.  :class:`Kappa` turns a :class:`wingopt.Stiffness`,
a callable on [0, 1] or a positive number into one object with a vectorised
``f``, a fast ``scalar`` and the breakpoints where integrators restart.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import replace

import numpy as np
from scipy import integrate, optimize, special

from .._checks import real
from ..model.scene import BOUNDARY_CONDITIONS
from ..model.stiffness import Stiffness

__all__ = [
    "CONVERGED_TOL",
    "Kappa",
    "brackets",
    "chord_value",
    "count",
    "end_name",
    "finished",
    "scan_grid",
    "uniform_estimate_for_chord",
]

#: Boundary residual below which a shooting solution counts as converged.
CONVERGED_TOL = 1e-9


# ============================================================================ input checks
def count(name: str, value, minimum: int) -> int:
    """``value`` as an int >= ``minimum``, or a TypeError/ValueError naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def end_name(name: str, value) -> str:
    """An end condition in the Scene's vocabulary (``"pinned"``, ``"clamped"``), lower-cased."""
    if not isinstance(value, str) or value.lower() not in BOUNDARY_CONDITIONS:
        hint = (
            " (did you mean 'clamped'?)"
            if isinstance(value, str) and value.lower() in ("fixed", "clamp")
            else ""
        )
        raise ValueError(f"{name} must be one of {BOUNDARY_CONDITIONS}, got {value!r}{hint}")
    return value.lower()


def chord_value(chord) -> float:
    """A displacement-control chord ``d = x(1)`` in (-1, 1), or a ValueError naming ``chord``."""
    chord = real("chord", chord)
    if not -1.0 < chord < 1.0:
        raise ValueError(f"chord must lie in (-1, 1) (the margin has unit length), got {chord!r}")
    return chord


def finished(result, started: float):
    """``result`` with ``wall_time`` set to the seconds since ``started`` (``perf_counter``)."""
    return replace(result, wall_time=time.perf_counter() - started)


# ============================================================================ stiffness
class Kappa:
    """Stiffness on the unit interval: vectorised ``f``, fast ``scalar`` and breakpoints.

    Parameters
    ----------
    kappa : Stiffness, callable or float
        A :class:`wingopt.Stiffness` (mapped with ``on_unit_interval()``; its
        ``unit_breakpoints`` become integration restarts), a vectorised callable
        ``s -> kappa(s)`` on [0, 1] (an optional ``unit_breakpoints`` attribute is
        used), or a positive number (uniform stiffness).
    name : str
        Argument name for error messages.

    Attributes
    ----------
    constant : float or None
        The value of a uniform stiffness given as a number.
    breakpoints : tuple of float
        Sorted breakpoints in (0, 1).
    min, max : float
        Extremes of kappa on a 401-point grid plus the breakpoints.
    effective : float
        Rayleigh estimate ``2 int kappa sin^2(pi s) ds`` of the buckling stiffness.
    label : str
        A name for logs.
    """

    def __init__(self, kappa, name: str = "kappa"):
        self.constant = None
        if isinstance(kappa, Stiffness):
            fun = kappa.on_unit_interval()
            bps = tuple(float(b) for b in kappa.unit_breakpoints)
            self.label = kappa.name
        elif isinstance(kappa, (int, float, np.integer, np.floating)) and not isinstance(
            kappa, bool
        ):
            value = real(name, kappa, positive=True)
            self.constant = value
            fun = lambda s: np.full(np.shape(s), value)
            bps = ()
            self.label = f"uniform {value:g}"
        elif callable(kappa):
            fun = kappa
            bps = tuple(float(b) for b in getattr(kappa, "unit_breakpoints", ()))
            self.label = getattr(kappa, "__name__", "kappa")
        else:
            raise TypeError(
                f"{name} must be a Stiffness, a callable on [0, 1] or a positive number, "
                f"got {type(kappa).__name__}"
            )
        self._fun = fun
        self.breakpoints = tuple(b for b in sorted(set(bps)) if 0.0 < b < 1.0)
        grid = np.unique(np.concatenate([np.linspace(0.0, 1.0, 401), self.breakpoints]))
        try:
            vals = self.f(grid)
        except Exception as exc:  # a user callable that cannot take arrays
            raise TypeError(f"{name} must accept an ndarray of s in [0, 1]: {exc}") from exc
        if not np.all(np.isfinite(vals)):
            raise ValueError(f"{name} returned non-finite values (NaN or inf) on [0, 1]")
        if np.any(vals <= 0):
            raise ValueError(
                f"{name} must be > 0 on [0, 1]; got min {vals.min():.3g} "
                f"at s={grid[np.argmin(vals)]:.4g}"
            )
        self.min = float(vals.min())
        self.max = float(vals.max())
        # Rayleigh estimate of the buckling stiffness with the mode phi = cos(pi s):
        # F_cr ~ pi^2 kappa_eff, kappa_eff = 2 int kappa sin^2(pi s) ds.
        w = 2.0 * np.sin(np.pi * grid) ** 2
        self.effective = float(integrate.trapezoid(vals * w, grid))

    def f(self, s) -> np.ndarray:
        """kappa at ``s`` (any shape), a float array of the shape of ``s``."""
        s = np.asarray(s, dtype=float)
        return np.broadcast_to(np.asarray(self._fun(s), dtype=float), s.shape).astype(float)

    def scalar(self, s: float) -> float:
        """kappa at one arc length ``s`` (a float; fast for a uniform stiffness)."""
        if self.constant is not None:
            return self.constant
        return float(self.f(np.array([s]))[0])

    def segments(self) -> list[tuple[float, float]]:
        """The intervals ``(a, b)`` between consecutive breakpoints, covering [0, 1]."""
        knots = (0.0, *self.breakpoints, 1.0)
        return list(itertools.pairwise(knots))

    def derivative(self, s, h: float = 1e-5) -> np.ndarray:
        """Central finite difference of kappa (one-sided at the ends), shape of ``s``."""
        s = np.asarray(s, dtype=float)
        lo = np.clip(s - h, 0.0, 1.0)
        hi = np.clip(s + h, 0.0, 1.0)
        return (self.f(hi) - self.f(lo)) / (hi - lo)


# ============================================================================ root scans
def scan_grid(lo: float, hi: float, n: int) -> np.ndarray:
    """``n`` equally spaced interior angles of ``(lo, hi)``, shape ``(n,)``."""
    return np.linspace(lo, hi, n + 2)[1:-1]


def brackets(grid: np.ndarray, values: np.ndarray) -> list[tuple[float, float]]:
    """Sign-change brackets ``(a, b)`` of ``values`` on ``grid`` (both shape ``(n,)``).

    A value that is exactly zero gives the degenerate bracket ``(g, g)``.
    """
    out = []
    for i in range(grid.size - 1):
        fa, fb = values[i], values[i + 1]
        if fa == 0.0:
            out.append((grid[i], grid[i]))
        elif fa * fb < 0.0:
            out.append((grid[i], grid[i + 1]))
    if values[-1] == 0.0:
        out.append((grid[-1], grid[-1]))
    return out


def uniform_estimate_for_chord(d: float, kappa_eff: float) -> tuple[float, float]:
    """``(phi0, F)`` of the uniform elastica (stiffness ``kappa_eff``) with chord ``d``."""

    def g(alpha):
        m = math.sin(alpha / 2.0) ** 2
        return 2.0 * special.ellipe(m) / special.ellipk(m) - 1.0 - d

    lo, hi = 1e-6, math.pi - 1e-9
    if g(lo) * g(hi) > 0:
        alpha = 0.5 * math.pi
    else:
        alpha = optimize.brentq(g, lo, hi, xtol=1e-12)
    K = special.ellipk(math.sin(alpha / 2.0) ** 2)
    return alpha, float(4.0 * K * K * kappa_eff)
