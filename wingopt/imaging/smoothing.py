"""A margin's curvature content, its normalisation, and its smoothing in arc length.

- :func:`curvature_content` -- how much a margin bends (:class:`CurvatureContent`);
- :func:`normalise_margin` -- translate, rotate, reflect and scale so that the
  margin runs from ``(0, 0)`` to ``(d, 0)`` above the chord, clockwise
  (:class:`NormalisedMargin`);
- :func:`smooth_margin` -- smoothing in arc length with an automatically chosen
  level, giving ``phi``, ``phi'`` and ``phi''`` with ``y = phi' = 0`` at the hinges
  (:class:`SmoothMargin`).

Coordinates: the normalised margin has length 1 (the length of the smoothed
curve), the force line (chord) along +x, and the blade between margin and chord
at ``y > 0``.  In these coordinates a margin that turns towards the chord has
``phi' y <= 0``, and the pinned-pinned first integral reads
``kappa phi' = -y + (p/2)(|r - c|^2 - |c|^2)``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from wingopt._lazy import LazyModule

from .polyline import cross

__all__ = [
    "IMAGE_MIN_WIDTH",
    "CurvatureContent",
    "NormalisedMargin",
    "SmoothMargin",
    "curvature_content",
    "normalise_margin",
    "smooth_margin",
]

#: Loaded on first use (``import wingopt`` does not need it).
ndi = LazyModule("scipy.ndimage")

log = logging.getLogger(__name__)

#: Default floor (margin lengths) on the smoothing window for margins traced from images:
#: a local quintic over 8 % of L, about a Gaussian of 1 % of L.
IMAGE_MIN_WIDTH = 0.08


# ----------------------------------------------------------------------------- curvature content
@dataclass(frozen=True)
class CurvatureContent:
    """How much a margin bends: lets a caller refuse to infer kappa from a straight line.

    Attributes
    ----------
    height : float
        Largest distance of the margin from its chord, in margin lengths (``max |y| / L``).
    turning : float
        Total absolute turning of the tangent (radians) of the margin resampled at
        ``samples`` equal arc-length steps (coarse enough to ignore pixel noise).
    chord : float
        Chord over length, ``d / L``.
    straight : bool
        ``height < height_tol``: too straight for stiffness inference.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.imaging.smoothing import curvature_content
    >>> line = np.column_stack([np.linspace(0, 1, 20), np.zeros(20)])
    >>> c = curvature_content(line)
    >>> c.straight, round(c.chord, 3)
    (True, 1.0)
    """

    height: float
    turning: float
    chord: float
    straight: bool


def curvature_content(points, *, height_tol: float = 0.02, samples: int = 64) -> CurvatureContent:
    """Curvature content of an ordered open margin (see :class:`CurvatureContent`).

    Parameters
    ----------
    points : array_like, shape (M, 2)
    height_tol : float
        A margin whose largest distance from the chord is below this fraction of
        its length is reported ``straight`` (a straight margin carries no
        information on kappa: the first integral is 0 = 0).
    samples : int
        Resampling for the turning.

    Returns
    -------
    CurvatureContent

    Examples
    --------
    A half circle: its height is 1 / pi of its length; the 64 chords of its resampling
    turn by 63/64 of pi.

    >>> import numpy as np
    >>> t = np.linspace(0.0, np.pi, 200)
    >>> arc = np.column_stack([1 - np.cos(t), np.sin(t)])      # a half circle, radius 1
    >>> from wingopt.imaging.smoothing import curvature_content
    >>> c = curvature_content(arc)
    >>> print(f"{c.height:.3f} {c.turning:.3f} {c.straight}")
    0.318 3.092 False
    """
    pts = np.asarray(points, dtype=float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    L = seg.sum()
    if not L > 0:
        raise ValueError("points: the margin has zero length")
    chord = pts[-1] - pts[0]
    d = float(np.hypot(*chord))
    e = chord / d if d > 0 else np.array([1.0, 0.0])
    height = float(np.max(np.abs(cross(e, pts - pts[0])))) / L
    s = np.r_[0.0, np.cumsum(seg)]
    u = np.linspace(0.0, L, int(samples) + 1)
    r = np.column_stack([np.interp(u, s, pts[:, 0]), np.interp(u, s, pts[:, 1])])
    ang = np.unwrap(np.arctan2(*np.diff(r, axis=0).T[::-1]))
    turning = float(np.sum(np.abs(np.diff(ang))))
    return CurvatureContent(height, turning, float(d / L), bool(height < height_tol))


# ----------------------------------------------------------------------------- normalisation
@dataclass(frozen=True)
class NormalisedMargin:
    """A margin in normalised coordinates and the map back to the input's.

    Attributes
    ----------
    points : ndarray, shape (M, 2)
        ``(R (p - origin)) / scale`` with the reflection folded into ``R``:
        the first point at (0, 0), the last at (d, 0), the margin mostly at y > 0.
    origin : ndarray, shape (2,)
    matrix : ndarray, shape (2, 2)
        Orthogonal (rotation, possibly times a reflection).
    scale : float
        Length unit (the polyline length unless reset by :meth:`rescaled`).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.imaging.smoothing import normalise_margin
    >>> pts = np.array([[10.0, 5.0], [12.0, 9.0], [14.0, 5.0]])
    >>> nm = normalise_margin(pts)
    >>> round(nm.scale, 3), np.allclose(nm.to_input(nm.points), pts)
    (8.944, True)
    """

    points: np.ndarray
    origin: np.ndarray
    matrix: np.ndarray
    scale: float

    def to_input(self, xy) -> np.ndarray:
        """Map normalised points ``(K, 2)`` back to input coordinates."""
        xy = np.asarray(xy, dtype=float)
        return (xy * self.scale) @ self.matrix + self.origin

    def from_input(self, points) -> np.ndarray:
        """Map input points ``(K, 2)`` to normalised coordinates (the inverse of :meth:`to_input`)."""
        return ((np.asarray(points, dtype=float) - self.origin) @ self.matrix.T) / self.scale

    def rescaled(self, factor: float) -> NormalisedMargin:
        """Same map with the length unit multiplied by ``factor``."""
        return NormalisedMargin(self.points / factor, self.origin, self.matrix, self.scale * factor)


def normalise_margin(points) -> NormalisedMargin:
    """Translate, rotate, reflect and scale an ordered open margin.

    Parameters
    ----------
    points : array_like, shape (M, 2)

    Returns
    -------
    NormalisedMargin
        First point at the origin, last on +x, length 1 (polyline), and the
        margin on the y > 0 side of the chord (by its signed area), so that it
        runs clockwise: up, over, down.

    Examples
    --------
    A half circle in pixel coordinates, below its chord: it comes back above it, of
    length 1.

    >>> import numpy as np
    >>> from wingopt.imaging.smoothing import normalise_margin
    >>> t = np.linspace(0.0, np.pi, 200)
    >>> arc = np.column_stack([100 + 50 * (1 - np.cos(t)), 300 - 50 * np.sin(t)])
    >>> nm = normalise_margin(arc)
    >>> print(np.round(nm.points[[0, -1]], 3).tolist(), round(float(nm.points[:, 1].max()), 3))
    [[0.0, 0.0], [0.637, 0.0]] 0.318
    """
    pts = np.asarray(points, dtype=float)
    origin = pts[0].copy()
    chord = pts[-1] - origin
    dlen = np.hypot(*chord)
    if dlen <= 0:
        raise ValueError("points: the hinge points coincide (zero chord)")
    e1 = chord / dlen
    R = np.array([e1, [-e1[1], e1[0]]])  # rows: new x and y axes
    q = (pts - origin) @ R.T
    x, y = q[:, 0], q[:, 1]
    area = 0.5 * np.sum(x[:-1] * y[1:] - x[1:] * y[:-1])  # closed by the chord (y = 0)
    if area > 0:  # counter-clockwise above -> the margin is below the chord: reflect
        R = np.array([R[0], -R[1]])
    q = (pts - origin) @ R.T
    L = np.hypot(*np.diff(q, axis=0).T).sum()
    q /= L
    q[0] = 0.0
    q[-1, 1] = 0.0
    return NormalisedMargin(q, origin, R, float(L))


# ----------------------------------------------------------------------------- smoothing
@dataclass(frozen=True)
class SmoothMargin:
    """A smoothed margin on a uniform arc-length grid (normalised units).

    Attributes
    ----------
    s : ndarray, shape (n,)
        Arc length in [0, 1] of the smoothed curve.
    x, y, phi, dphi, ddphi : ndarray, shape (n,)
        Position, tangent angle and its first two derivatives in s.
    width : float
        Savitzky-Golay window length in units of the margin length.
    noise : float
        Estimated contour noise (standard deviation per coordinate), margin lengths.
    rule : str
        How ``width`` was chosen ("gcv", "noise" or "user").
    normalised : NormalisedMargin
        The map to the input's coordinates (scale = smoothed length).
    data : ndarray, shape (M, 2)
        The input points in the same normalised coordinates.
    gcv : dict
        The widths tried and their scores, and ``"window"``: the window as the ``smoothing``
        float that reproduces this smoothing on the same points, in any units or orientation
        (``width`` is in the smoothed length, which is shorter where the window cuts
        corners).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> t = np.linspace(0.0, np.pi, 300)
    >>> sm = smooth_margin(np.column_stack([1 - np.cos(t), np.sin(t)]), smoothing=0.05, samples=101)
    >>> sm.s.shape, sm.rule, round(sm.chord, 3)
    ((101,), 'user', 0.637)
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    phi: np.ndarray
    dphi: np.ndarray
    ddphi: np.ndarray
    width: float
    noise: float
    rule: str
    normalised: NormalisedMargin
    data: np.ndarray
    gcv: dict = field(default_factory=dict, compare=False)

    @property
    def chord(self) -> float:
        """Chord length |r(1) - r(0)| in margin lengths."""
        return float(np.hypot(self.x[-1] - self.x[0], self.y[-1] - self.y[0]))

    @property
    def window(self) -> float:
        """The ``smoothing`` float that reproduces this smoothing (see ``gcv["window"]``)."""
        return float(self.gcv.get("window", self.width))


POLYORDER = 5


def _window_samples(width, h, m):
    """Odd Savitzky-Golay window (samples) for a width in margin lengths."""
    w = int(round(width / h))
    w = max(w, POLYORDER + 2)
    w = min(w, m - 1 if (m - 1) % 2 else m - 2)
    return w if w % 2 else w + 1


def _savgol_coeffs(window, derivs=range(4)):
    """Savitzky-Golay (order 5) convolution kernels for the derivatives ``derivs`` (per sample).

    The least-squares fit of a quintic to ``window`` samples, in the scaled abscissa
    ``x / half`` (well conditioned for any window) via a QR factorisation; row ``d`` of the
    result is the kernel (in convolution order) of the d-th derivative at the centre --
    :func:`scipy.signal.savgol_coeffs` ``(window, 5, deriv=d)``.
    """
    half = window // 2
    x = np.arange(half, -half - 1, -1, dtype=float) / max(half, 1)  # reversed: convolution
    V = x[:, None] ** np.arange(POLYORDER + 1)[None, :]
    Q, R = np.linalg.qr(V)
    out = []
    for d in derivs:
        e = np.zeros(POLYORDER + 1)
        e[d] = float(np.prod(np.arange(1, d + 1))) / max(half, 1) ** d
        out.append(Q @ np.linalg.solve(R.T, e))
    return np.asarray(out)


def _fft_len(n):
    return 1 << max(int(n) - 1, 1).bit_length()


class _Extended:
    """Both coordinates extended by point reflection through each hinge, and their spectra.

    One extension (``pad`` samples each side) and one FFT serve every window up to ``pad``:
    the odd reflection of a shorter pad is the inner part of the longer one.
    """

    def __init__(self, X, Y, pad):
        self.m = X.size
        self.pad = int(pad)
        ext = np.pad(
            np.vstack([X, Y]), ((0, 0), (self.pad, self.pad)), mode="reflect", reflect_type="odd"
        )
        self.n = _fft_len(ext.shape[1] + self.pad)
        self.spec = np.fft.rfft(ext, self.n, axis=1)

    def filter(self, window, derivs=range(4)):
        """Smoothed values/derivatives (per sample): array (len(derivs), 2, m)."""
        if window > self.pad:
            raise ValueError("window longer than the reflected extension")
        K = np.fft.rfft(_savgol_coeffs(window, derivs), self.n, axis=1)
        full = np.fft.irfft(self.spec[None, :, :] * K[:, None, :], self.n, axis=2)
        a = self.pad + window // 2
        return full[:, :, a : a + self.m]


def _smooth_xy(X, Y, window):
    """Savitzky-Golay (order 5) values and derivatives 0..3 per sample, point-reflected ends."""
    f = _Extended(X, Y, window).filter(window)
    return [[f[k, 0] for k in range(4)], [f[k, 1] for k in range(4)]]


def _centre_weight(window):
    return float(_savgol_coeffs(window, (0,))[0, window // 2])


def _noise_estimate(X, Y):
    """Noise std per coordinate from third differences (robust MAD), sample units."""
    d = np.concatenate([np.diff(X, 3), np.diff(Y, 3)])
    return 1.4826 * np.median(np.abs(d - np.median(d))) / np.sqrt(20.0)


def smooth_margin(
    points,
    *,
    smoothing="gcv",
    samples: int = 401,
    density: int | None = None,
    widths=None,
    min_width: float = 0.0,
) -> SmoothMargin:
    """Smooth an ordered open margin and compute phi, phi', phi''.

    The points are normalised (:func:`normalise_margin`) and parametrised by the
    arc length ``t`` of a lightly pre-smoothed copy (an 11-point moving average,
    so that noise does not inflate the length), then resampled uniformly in
    ``t`` at ``density`` points (default: the input count, clipped to [400, 4000]).
    The chord line is subtracted from ``x(t)`` (the trend; ``y`` is already 0 at
    both ends), both coordinates are extended by point reflection through each
    hinge -- so the smoothed curve keeps its ends and has zero curvature there,
    ``y = phi' = 0`` at the hinges -- and smoothed by local polynomials of order 5
    (Savitzky-Golay) with derivatives of orders 0-3.  The window ``width`` is

    - ``"gcv"``: the minimiser of generalised cross-validation
      ``n RSS / (n - tr H)^2`` over a log grid of windows (``tr H`` is n times
      the filter's centre weight);
    - ``"noise"``: the largest window whose residual RMS does not exceed the
      noise estimated from third differences (discrepancy principle);
    - a float: the window length in units of the margin length.

    The smoothed curve's own arc length ``s`` is then computed, the unit of
    length is reset to it (so the margin length is 1), and phi and its
    derivatives are interpolated onto ``samples`` uniform points in s.

    Parameters
    ----------
    points : array_like, shape (M, 2)
    smoothing : {"gcv", "noise"} or float
    samples : int
        Output grid size n.
    density : int, optional
        Resampling density before smoothing.
    widths : array_like, optional
        Candidate windows (margin lengths) for "gcv"/"noise".
    min_width : float
        Floor on the automatically chosen window (margin lengths).  Pixel outlines
        need one: GCV sees bristle- and fringe-scale wiggles as signal and picks
        windows below 1 % of L (see :data:`IMAGE_MIN_WIDTH`).

    Returns
    -------
    SmoothMargin

    Examples
    --------
    A noisy half circle: the tangent turns by pi at the rate pi per margin length.

    >>> import numpy as np
    >>> from wingopt.imaging.smoothing import smooth_margin
    >>> t = np.linspace(0.0, np.pi, 400)
    >>> rng = np.random.default_rng(0)
    >>> arc = np.column_stack([1 - np.cos(t), np.sin(t)]) + 1e-3 * rng.standard_normal((400, 2))
    >>> sm = smooth_margin(arc, samples=101)
    >>> print(f"{sm.phi[0] - sm.phi[-1]:.1f} {np.median(np.abs(sm.dphi)):.1f} {sm.rule}")
    3.1 3.1 gcv
    """
    norm = normalise_margin(points)
    q = norm.points
    t, X, Y, t_raw = _resample(q, density)
    h = t[1] - t[0]
    x0, x1 = X[0], X[-1]
    Xd = X - (x0 + (x1 - x0) * t)  # the chord line is the trend
    noise = _noise_estimate(q[:, 0] - (x0 + (x1 - x0) * t_raw), q[:, 1])
    window, rule, wins, scores = _choose_window(Xd, Y, h, noise, smoothing, widths, min_width)
    width = window * h
    (xs, x1d, x2d, x3d), (ys, y1d, y2d, y3d) = _smooth_xy(Xd, Y, window)
    xs = xs + x0 + (x1 - x0) * t
    x1d = x1d / h + (x1 - x0)
    derivs = (x1d, x2d / h**2, x3d / h**3, y1d / h, y2d / h**2, y3d / h**3)
    sg, xg, yg, phig, d1, d2, Ls = _on_arc_length(xs, ys, derivs, h, int(samples))
    norm2 = norm.rescaled(Ls)
    log.debug(
        "smooth_margin: window %.3g (%s), noise %.3g, length factor %.5f", width, rule, noise, Ls
    )
    return SmoothMargin(
        sg,
        xg,
        yg,
        phig,
        d1,
        d2,
        float(width / Ls),
        float(noise / Ls),
        rule,
        norm2,
        norm2.points,
        {"widths": wins * h, "scores": np.asarray(scores), "window": float(width)},
    )


def _resample(q, density):
    """Uniform resampling in the arc length of a lightly pre-smoothed copy:
    (t (m,), X (m,), Y (m,), t_raw (M,) the raw points' parameters)."""
    k = 5 if q.shape[0] > 30 else 1
    qs = np.column_stack(
        [
            ndi.uniform_filter1d(
                np.pad(q[:, i], 2 * k, mode="reflect", reflect_type="odd"), 2 * k + 1
            )[2 * k : -2 * k]
            for i in (0, 1)
        ]
    )
    t_raw = np.r_[0.0, np.cumsum(np.hypot(*np.diff(qs, axis=0).T))]
    t_raw /= t_raw[-1]
    m = int(np.clip(q.shape[0] if density is None else density, 400, 4000))
    t = np.linspace(0.0, 1.0, m)
    return t, np.interp(t, t_raw, q[:, 0]), np.interp(t, t_raw, q[:, 1]), t_raw


def _choose_window(Xd, Y, h, noise, smoothing, widths, min_width):
    """The Savitzky-Golay window (samples) by the smoothing rule: (window, rule, candidates, scores)."""
    m = Xd.size
    if widths is None:
        wins = np.unique(np.geomspace(POLYORDER + 4, m // 2, 36).astype(int) | 1)
    else:
        wins = np.unique([_window_samples(float(w), h, m) for w in np.atleast_1d(widths)])
    if not isinstance(smoothing, str):
        if isinstance(smoothing, bool):
            raise TypeError("smoothing must be 'gcv', 'noise' or a float")
        try:
            width = float(smoothing)
        except (TypeError, ValueError):
            raise TypeError(
                f"smoothing must be 'gcv', 'noise' or a float, got {type(smoothing).__name__}"
            ) from None
        if not np.isfinite(width) or width <= 0:
            raise ValueError(f"smoothing width must be > 0, got {width!r}")
        return _window_samples(width, h, m), "user", wins, []
    if smoothing not in ("gcv", "noise"):
        raise ValueError(f"smoothing must be 'gcv', 'noise' or a width > 0, got {smoothing!r}")
    scores, rss_list = [], []
    ext = _Extended(Xd, Y, int(np.max(wins)))  # one extension and FFT for all windows
    for W in wins:
        xs, ys = ext.filter(int(W), (0,))[0]
        rss = float(np.sum((xs - Xd) ** 2 + (ys - Y) ** 2))
        tr = m * _centre_weight(int(W))
        rss_list.append(rss)
        scores.append(2 * m * rss / max(2 * m - 2 * tr, 1e-300) ** 2)
    scores = np.asarray(scores)
    if smoothing == "gcv":
        window = int(wins[int(np.argmin(scores))])
    else:
        rms = np.sqrt(np.asarray(rss_list) / (2 * m))
        ok = np.nonzero(rms <= max(noise, 1e-12))[0]
        window = int(wins[ok[-1]]) if ok.size else int(wins[0])
    rule = smoothing
    if min_width > 0 and window * h < min_width:
        window = _window_samples(float(min_width), h, m)
        rule = f"{smoothing} (raised to the floor {min_width:g})"
    return window, rule, wins, scores


def _on_arc_length(xs, ys, derivs, h, samples):
    """Tangent angle and its derivatives on ``samples`` uniform points of the smoothed
    curve's own arc length, with the unit of length reset to that curve's length."""
    x1d, x2d, x3d, y1d, y2d, y3d = derivs
    v2 = x1d**2 + y1d**2
    v = np.sqrt(v2)
    qc = x1d * y2d - y1d * x2d
    dq = x1d * y3d - y1d * x3d
    dv2 = 2 * (x1d * x2d + y1d * y2d)
    k1 = qc / v**3  # phi' per unit length
    dk1_dt = dq / v**3 - 1.5 * qc * dv2 / v**5
    k2 = dk1_dt / v
    phi = np.unwrap(np.arctan2(y1d, x1d))
    sl = np.r_[0.0, np.cumsum(0.5 * (v[1:] + v[:-1]) * h)]
    Ls = sl[-1]
    su = sl / Ls
    sg = np.linspace(0.0, 1.0, samples)
    xg = np.interp(sg, su, xs) / Ls
    yg = np.interp(sg, su, ys) / Ls
    phig = np.interp(sg, su, phi)
    d1 = np.interp(sg, su, k1) * Ls
    d2 = np.interp(sg, su, k2) * Ls**2
    yg[0] = yg[-1] = 0.0
    d1[0] = d1[-1] = 0.0
    return sg, xg, yg, phig, d1, d2, Ls
