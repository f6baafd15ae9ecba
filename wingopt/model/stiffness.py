"""Bending-stiffness profiles kappa(s) along the margin.

A :class:`Stiffness` is a positive function on ``s in [0, length]``.  Values are
in the user's units (force x length^2); the scene divides by ``F L^2`` to get the
nondimensional profile the solvers use.  Profiles are immutable: ``scaled`` and
friends return new objects.

Factories
---------
- :meth:`Stiffness.from_function` -- any vectorised callable;
- :meth:`Stiffness.from_samples` -- piecewise linear or smoothing/interpolating spline;
- :meth:`Stiffness.constant`, :meth:`Stiffness.gaussian_bumps`,
  :meth:`Stiffness.domains` -- small parametric families.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from wingopt._checks import real

from .._lazy import LazyModule

__all__ = ["Stiffness"]

#: Loaded on first use (``import wingopt`` does not need it).
interpolate = LazyModule("scipy.interpolate")


def _positive(name: str, value) -> float:
    return real(name, value, positive=True)


@dataclass(frozen=True)
class Stiffness:
    """A bending-stiffness profile kappa(s) on ``s in [0, length]``.

    Parameters
    ----------
    function : callable
        Vectorised map ``ndarray s (n,) -> ndarray kappa (n,)``, s in ``[0, length]``.
    length : float
        Length of the domain (the margin length L in the user's units).
    breakpoints : tuple of float
        Interior points in ``(0, length)`` where kappa or its derivative jumps.
        Solvers and references place nodes or integration restarts there.
    name : str
        Label used in plots and metadata.

    Examples
    --------
    >>> import wingopt
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15)])
    >>> round(float(k(0.25)), 6)             # base plus the bump's amplitude at its centre
    0.12
    >>> float(wingopt.Stiffness.constant(0.1)(0.7))
    0.1
    """

    function: Callable[[np.ndarray], np.ndarray]
    length: float = 1.0
    breakpoints: tuple = ()
    name: str = "kappa"
    description: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        if not callable(self.function):
            raise TypeError(f"function must be callable, got {type(self.function).__name__}")
        object.__setattr__(self, "length", _positive("length", self.length))
        bps = tuple(sorted(float(b) for b in self.breakpoints))
        for b in bps:
            if not (0.0 < b < self.length):
                raise ValueError(f"breakpoints must lie inside (0, {self.length}), got {b}")
        object.__setattr__(self, "breakpoints", bps)

    # ------------------------------------------------------------------ evaluation
    def __call__(self, s):
        """kappa at arc length ``s``: a float for scalar ``s``, else an array of ``s``'s shape."""
        s_arr = np.asarray(s, dtype=float)
        flat = s_arr.reshape(-1)
        out = np.asarray(self.function(flat), dtype=float)
        if out.shape != flat.shape:  # a profile returning a scalar (or a broadcastable array)
            out = np.broadcast_to(out, flat.shape)
        return float(out[0]) if s_arr.ndim == 0 else out.reshape(s_arr.shape).copy()

    def sample(self, n: int = 201) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(s, kappa)`` on ``n`` equally spaced points, shapes ``(n,)``.

        Examples
        --------
        >>> import wingopt
        >>> s, kappa = wingopt.Stiffness.from_function(lambda s: 0.05 + 0.1 * s).sample(3)
        >>> s.tolist(), kappa.round(3).tolist()
        ([0.0, 0.5, 1.0], [0.05, 0.1, 0.15])
        """
        s = np.linspace(0.0, self.length, int(n))
        return s, self.validated(s)

    def validated(self, s) -> np.ndarray:
        """Evaluate at ``s`` and raise ``ValueError`` for NaN or non-positive values.

        Examples
        --------
        >>> import wingopt
        >>> wingopt.Stiffness.from_function(lambda s: 0.1 - s, name="ramp").validated([0.0, 0.5])
        Traceback (most recent call last):
        ...
        ValueError: stiffness 'ramp' must be > 0 everywhere; got min -0.4 at s=0.5
        """
        k = np.asarray(self(s), dtype=float)
        # a finite sum has only finite terms (NaN and inf carry through a sum); else the exact test
        if not math.isfinite(np.add.reduce(k, axis=None)) and not np.isfinite(k).all():
            raise ValueError(f"stiffness '{self.name}' returned non-finite values (NaN or inf)")
        if k.size and np.minimum.reduce(k, axis=None) <= 0:  # (finite by now: as (k <= 0).any())
            bad = np.asarray(s)[np.argmin(k)] if np.ndim(s) else s
            raise ValueError(
                f"stiffness '{self.name}' must be > 0 everywhere; got min {k.min():.3g} at s={float(bad):.4g}"
            )
        return k

    def on_unit_interval(self) -> Callable[[np.ndarray], np.ndarray]:
        """Return ``sigma -> kappa(sigma * length)`` for ``sigma in [0, 1]``."""
        L = self.length
        return lambda sigma: self(np.asarray(sigma, dtype=float) * L)

    @property
    def unit_breakpoints(self) -> tuple:
        """Breakpoints divided by ``length`` (in ``(0, 1)``)."""
        return tuple(b / self.length for b in self.breakpoints)

    # ------------------------------------------------------------------ transforms
    def scaled(self, factor: float) -> Stiffness:
        """Return ``factor * kappa`` (an overall stiffness factor); ``factor * k`` does the same.

        Examples
        --------
        >>> import wingopt
        >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15)])
        >>> round(k.scaled(2.0)(0.25), 6), round((3 * k)(0.25), 6)
        (0.24, 0.36)
        """
        factor = _positive("factor", factor)
        f = self.function
        return Stiffness(
            lambda s: factor * np.asarray(f(s), dtype=float),
            self.length,
            self.breakpoints,
            self.name,
            dict(self.description, factor=factor),
        )

    def __mul__(self, factor):
        if isinstance(factor, (int, float, np.floating, np.integer)):
            return self.scaled(float(factor))
        return NotImplemented

    __rmul__ = __mul__

    def with_length(self, length: float) -> Stiffness:
        """Stretch the same profile shape onto ``[0, length]`` (values unchanged).

        Examples
        --------
        >>> import wingopt
        >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15)])
        >>> long = k.with_length(2.0)
        >>> long.length, round(long(0.5), 6) == round(k(0.25), 6)      # the peak moves to s = 0.5
        (2.0, True)
        """
        length = _positive("length", length)
        f, L0 = self.function, self.length
        return Stiffness(
            lambda s: f(np.asarray(s, dtype=float) * (L0 / length)),
            length,
            tuple(b * length / L0 for b in self.breakpoints),
            self.name,
            self.description,
        )

    def reversed(self) -> Stiffness:
        """Profile read from the other end: ``kappa(L - s)``.

        Examples
        --------
        >>> import wingopt
        >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15)])
        >>> round(k.reversed()(0.75), 6), k.reversed().name
        (0.12, 'bumps (reversed)')
        """
        f, L = self.function, self.length
        return Stiffness(
            lambda s: f(L - np.asarray(s, dtype=float)),
            L,
            tuple(L - b for b in self.breakpoints),
            self.name + " (reversed)",
            self.description,
        )

    # ------------------------------------------------------------------ factories
    @classmethod
    def from_function(
        cls,
        function,
        *,
        length: float = 1.0,
        breakpoints: Sequence[float] = (),
        name: str = "kappa",
    ) -> Stiffness:
        """Wrap a vectorised callable ``s (n,) -> kappa (n,)`` defined on ``[0, length]``.

        ``breakpoints`` are the interior points where kappa or its derivative jumps.

        Examples
        --------
        >>> import numpy as np, wingopt
        >>> k = wingopt.Stiffness.from_function(lambda s: np.where(s < 0.5, 0.08, 0.04),
        ...                                     breakpoints=[0.5], name="two domains")
        >>> k(0.25), k(0.75), k.breakpoints
        (0.08, 0.04, (0.5,))
        """
        if not callable(function):
            raise TypeError(f"function must be callable, got {type(function).__name__}")
        return cls(function, length, tuple(breakpoints), name, {"kind": "function"})

    @classmethod
    def from_samples(
        cls, s, values, *, kind: str = "linear", length: float | None = None, name: str = "kappa"
    ) -> Stiffness:
        """Build a profile from samples.

        Parameters
        ----------
        s : array_like, shape (n,)
            Strictly increasing sample positions covering ``[0, length]``
            (``length`` defaults to ``s[-1]``).
        values : array_like, shape (n,)
            Positive stiffness samples.
        kind : {"linear", "spline", "pchip"}
            Piecewise linear (kinks become breakpoints), a natural cubic spline,
            or a shape-preserving monotone cubic (never overshoots below 0).

        Examples
        --------
        Three samples of a stiff middle, read between them in the three ways:

        >>> import wingopt
        >>> s, values = [0.0, 0.5, 1.0], [0.1, 0.2, 0.1]
        >>> [round(wingopt.Stiffness.from_samples(s, values, kind=kind)(0.25), 5)
        ...  for kind in ("linear", "spline", "pchip")]
        [0.15, 0.16875, 0.175]
        >>> wingopt.Stiffness.from_samples(s, values).breakpoints       # the linear kink
        (0.5,)
        """
        s = np.asarray(s, dtype=float)
        values = np.asarray(values, dtype=float)
        if s.ndim != 1 or values.ndim != 1 or s.shape != values.shape:
            raise ValueError(
                f"s and values must be 1-D arrays of equal length, got shapes {s.shape} and {values.shape}"
            )
        if s.size < 2:
            raise ValueError(f"s needs at least 2 samples, got {s.size}")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(values))):
            raise ValueError("s and values must be finite (no NaN or inf)")
        if np.any(np.diff(s) <= 0):
            raise ValueError("s must be strictly increasing")
        if np.any(values <= 0):
            raise ValueError(f"values must be > 0 (stiffness), got min {values.min():.3g}")
        L = float(s[-1]) if length is None else _positive("length", length)
        tol = 1e-9 * L
        if abs(s[0]) > tol or abs(s[-1] - L) > tol:
            raise ValueError(f"samples must cover [0, {L}]: s runs from {s[0]} to {s[-1]}")
        if kind == "linear":
            ss, vv = s.copy(), values.copy()
            fun = lambda q: np.interp(q, ss, vv)
            bps = tuple(float(b) for b in s[1:-1])
        elif kind == "spline":
            cs = interpolate.CubicSpline(s, values, bc_type="natural")
            fun = lambda q: cs(np.clip(q, 0.0, L))
            bps = ()
        elif kind == "pchip":
            cs = interpolate.PchipInterpolator(s, values)
            fun = lambda q: cs(np.clip(q, 0.0, L))
            bps = ()
        else:
            raise ValueError(f"kind must be 'linear', 'spline' or 'pchip', got {kind!r}")
        st = cls(
            fun,
            L,
            bps,
            name,
            {"kind": "samples", "interpolation": kind, "s": s.tolist(), "values": values.tolist()},
        )
        if kind == "spline":
            st.validated(np.linspace(0, L, 20 * s.size + 1))
        return st

    @classmethod
    def constant(cls, value: float, *, length: float = 1.0, name: str = "uniform") -> Stiffness:
        """Uniform stiffness ``kappa(s) = value``.

        Examples
        --------
        A uniform rod of length L buckles at F_cr = pi^2 kappa / L^2; above it, the wing
        is the closed-form elastica of the nondimensional stiffness kappa / (F L^2):

        >>> import numpy as np, wingopt
        >>> from wingopt.references import elliptic_alpha_for_force, elliptic_uniform
        >>> k, L = wingopt.Stiffness.constant(0.4, length=2.0), 2.0
        >>> f_cr = np.pi ** 2 * 0.4 / L ** 2
        >>> wingopt.solve(wingopt.Scene(stiffness=k, force=0.95 * f_cr), tolerance=1e-6).max_height
        0.0
        >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.5 * f_cr), tolerance=1e-6)
        >>> kappa = 0.4 / (1.5 * f_cr * L ** 2)
        >>> exact = elliptic_uniform(elliptic_alpha_for_force(1.0, kappa), kappa)
        >>> round(exact.force_ratio, 6), bool(abs(shape.chord - L * exact.chord) < 1e-5)
        (1.5, True)
        """
        value = _positive("value", value)
        return cls(
            lambda s: np.full(np.shape(s), value),
            length,
            (),
            name,
            {"kind": "constant", "value": value},
        )

    @classmethod
    def gaussian_bumps(
        cls,
        base: float,
        bumps: Sequence[Sequence[float]],
        *,
        scale: float = 1.0,
        length: float = 1.0,
        name: str = "bumps",
    ) -> Stiffness:
        """``scale * (base + sum_i a_i exp(-((s/L - c_i)/w_i)^2))``.

        Parameters
        ----------
        base : float
            Background stiffness (> 0).
        bumps : sequence of (amplitude, centre, width)
            ``centre`` and ``width`` are in units of the length (in ``[0, 1]``);
            amplitudes may be negative as long as kappa stays positive.

        Examples
        --------
        >>> import wingopt
        >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15)], length=2.0)
        >>> round(k(0.5), 6), round(k(2.0), 4)             # the bump at s/L = 0.25; the base far off
        (0.12, 0.04)
        >>> wingopt.Stiffness.gaussian_bumps(0.04, [(-0.05, 0.5, 0.1)])
        Traceback (most recent call last):
        ...
        ValueError: stiffness 'bumps' must be > 0 everywhere; got min -0.01 at s=0.5
        """
        base = _positive("base", base)
        scale = _positive("scale", scale)
        b = np.asarray(bumps, dtype=float).reshape(-1, 3) if len(bumps) else np.zeros((0, 3))
        if np.any(b[:, 2] <= 0):
            raise ValueError("bumps: every width must be > 0")
        L = float(length)
        # the bumps along a leading axis, (3, bumps, 1): amplitudes, centres, widths as columns against
        # a 1-D s, so that the sum over the bumps is one reduction over contiguous rows.  Below 8
        # bumps numpy adds them in the same order as np.sum(..., axis=-1) over a trailing axis (the
        # same values to the last bit); from 8 on it adds that axis pairwise, so that form is kept
        # (a division by L = 1 and a product with scale = 1 change no bit: they are left out)
        cols = np.ascontiguousarray(b.T)[:, :, None]
        cols1 = tuple(cols)
        few = len(b) < 8
        # the bumps as plain floats, for a 1-D s: the same operations bump by bump with a scalar
        # operand (no broadcasting), summed in the reduction's order (rows added one after another)
        rows = [tuple(r) for r in b.tolist()] if 0 < len(b) < 8 else None

        def fun(s):
            t = np.asarray(s, dtype=float)
            if not few:
                t = t[..., None] / L
                return scale * (
                    base + np.sum(b[:, 0] * np.exp(-(((t - b[:, 1]) / b[:, 2]) ** 2)), axis=-1)
                )
            if L != 1.0:
                t = t / L
            if rows is not None and t.ndim == 1:
                k = None
                for ai, ci, wi in rows:
                    u = t - ci
                    np.divide(u, wi, u)
                    np.multiply(u, u, u)  # (np.square's product)
                    np.negative(u, u)
                    np.exp(u, u)
                    np.multiply(u, ai, u)
                    if k is None:
                        k = u
                    else:
                        np.add(k, u, k)
                np.add(k, base, k)
                return k if scale == 1.0 else scale * k
            a, c, w = cols1 if t.ndim == 1 else cols.reshape((3, -1) + (1,) * t.ndim)
            # a * exp(-((t - c) / w)^2), each step in place in one (bumps, ...) array
            u = t - c
            np.divide(u, w, u)
            np.square(u, u)
            np.negative(u, u)
            np.exp(u, u)
            np.multiply(a, u, u)
            k = base + np.add.reduce(u, axis=0)
            return k if scale == 1.0 else scale * k

        st = cls(
            fun,
            length,
            (),
            name,
            {"kind": "gaussian_bumps", "base": base, "bumps": b.tolist(), "scale": scale},
        )
        st.validated(np.linspace(0, L, 2001))
        return st

    @classmethod
    def domains(
        cls,
        values: Sequence[float],
        boundaries: Sequence[float],
        *,
        smoothness: float = 0.02,
        length: float = 1.0,
        name: str = "domains",
    ) -> Stiffness:
        """Piecewise-constant domains joined by smooth (tanh) steps.

        Parameters
        ----------
        values : sequence of float, length n
            Stiffness in each domain, from s = 0 to s = L.
        boundaries : sequence of float, length n - 1
            Domain boundaries in units of the length, strictly increasing in (0, 1).
        smoothness : float
            Step width in units of the length; 0 gives sharp jumps (then the
            boundaries are reported as breakpoints).

        Examples
        --------
        >>> import wingopt
        >>> sharp = wingopt.Stiffness.domains([0.08, 0.03], [0.5], smoothness=0)
        >>> sharp(0.49), sharp(0.5), sharp.breakpoints
        (0.08, 0.03, (0.5,))
        >>> round(wingopt.Stiffness.domains([0.08, 0.03], [0.5])(0.5), 6)   # a tanh step: the mean
        0.055
        """
        v = np.asarray(values, dtype=float)
        bd = np.asarray(boundaries, dtype=float)
        if v.ndim != 1 or v.size < 1:
            raise ValueError("values must be a non-empty 1-D sequence")
        if np.any(~np.isfinite(v)) or np.any(v <= 0):
            raise ValueError(f"values must be finite and > 0, got {v.tolist()}")
        if bd.shape != (v.size - 1,):
            raise ValueError(
                f"boundaries must have len(values) - 1 = {v.size - 1} entries, got {bd.size}"
            )
        if np.any(np.diff(bd) <= 0) or np.any((bd <= 0) | (bd >= 1)):
            raise ValueError("boundaries must be strictly increasing inside (0, 1)")
        if smoothness < 0 or not np.isfinite(smoothness):
            raise ValueError(f"smoothness must be >= 0, got {smoothness}")
        L = float(length)
        jumps = np.diff(v)

        def fun(s):
            t = np.asarray(s, dtype=float)[..., None] / L
            if smoothness == 0:
                steps = (t >= bd).astype(float)
            else:
                steps = 0.5 * (1.0 + np.tanh((t - bd) / smoothness))
            return v[0] + np.sum(jumps * steps, axis=-1)

        bps = tuple(bd * L) if smoothness == 0 else ()
        return cls(
            fun,
            length,
            bps,
            name,
            {
                "kind": "domains",
                "values": v.tolist(),
                "boundaries": bd.tolist(),
                "smoothness": smoothness,
            },
        )
