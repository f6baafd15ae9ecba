"""Named stiffness profiles used throughout the paper reproductions and tests.

All are nondimensional (kappa / (F L^2)) on s in [0, 1].  The paper gives its
profiles only as plots; these are hand-constructed to follow its description
(anterior and posterior peaks, a soft distal region), and the problem scripts
check the shape facts the paper states for them.
"""

from __future__ import annotations

import numpy as np

from wingopt.model.stiffness import Stiffness

__all__ = [
    "two_bump",
    "contrast_profile",
    "fig5_symmetric",
    "fig5_shifted",
    "fig5_long_tail",
    "step_profile",
    "asymmetric_bump",
    "fig2c_nonuniform",
    "fig6_drosophila_veinless",
    "fig6_zygaenidae",
    "fig6_tortricidae",
    "fig6_crambidae",
    "fig6_eustheniidae",
    "SPECIES",
    "NAMED",
    "named",
]


def two_bump(c: float = 1.0, shift: float | None = None) -> Stiffness:
    """The test family ``c (0.01 + 0.05 g(0.2) + 0.05 g(0.8))``, g a Gaussian of width 0.12.

    With ``shift`` set, a second-peak variant: the posterior bump moves to ``shift``.
    ``c`` scales the whole profile: at F = 1, ``two_bump(1)`` is soft enough to loop
    (a self-crossing margin, chord < 0), ``two_bump(3)`` has wings.

    Examples
    --------
    Two equal peaks of 0.06 c over a soft middle, mirror-symmetric about s = 1/2:

    >>> import numpy as np
    >>> from wingopt import profiles
    >>> k = profiles.two_bump(3.0)
    >>> print(f"{k(0.2):.3f} {k(0.5):.4f} {k(0.8):.3f}")
    0.180 0.0306 0.180
    >>> s = np.linspace(0.0, 1.0, 101)
    >>> bool(np.allclose(k(s), k(1.0 - s)))
    True
    >>> print(f"{profiles.two_bump(1.0, shift=0.6)(0.6):.3f}")     # the posterior peak moved
    0.060
    """
    second = 0.8 if shift is None else float(shift)
    return Stiffness.gaussian_bumps(
        0.01,
        [(0.05, 0.2, 0.12), (0.05, second, 0.12)],
        scale=c,
        name=f"two-bump c={c:g}" + ("" if shift is None else f" shift={second:g}"),
    )


def asymmetric_bump() -> Stiffness:
    """A smooth asymmetric profile used for convergence and benchmark runs.

    ``0.04 + 0.08 g(0.25, 0.15) + 0.04 g(0.7, 0.1)``, g a Gaussian of centre and width:
    a stiff anterior peak, a milder posterior one.

    Examples
    --------
    >>> import wingopt
    >>> from wingopt import profiles
    >>> k = profiles.asymmetric_bump()
    >>> print(f"{k(0.25):.3f} {k(0.75):.3f}")         # not symmetric: kappa(s) != kappa(1 - s)
    0.120 0.071
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), tolerance=1e-6)
    >>> shape.success, round(shape.chord, 2)
    (True, 0.26)
    """
    return Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)], name="asymmetric")


def contrast_profile(contrast: float) -> Stiffness:
    """A wing-like two-bump profile with kappa max / min about ``contrast`` (the family the
    inference recovery tests use): soft enough to be a wing, stiff enough not to loop.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt import profiles
    >>> kappa = profiles.contrast_profile(10.0)(np.linspace(0.0, 1.0, 1001))
    >>> round(float(kappa.max() / kappa.min()), 1)
    10.0
    """
    base = 0.06 / np.sqrt(float(contrast))
    return Stiffness.gaussian_bumps(
        base,
        [(base * (contrast - 1), 0.3, 0.12), (base * (contrast - 1) * 0.6, 0.72, 0.1)],
        name=f"contrast {contrast:g}",
    )


def step_profile(smoothness: float = 0.0) -> Stiffness:
    """Three domains (stiff proximal-anterior, soft distal, stiff posterior).

    kappa = 0.08, 0.03, 0.06 on (0, 0.3), (0.3, 0.7), (0.7, 1), joined by tanh steps
    of width ``smoothness`` (0: sharp jumps, reported as breakpoints).

    Examples
    --------
    >>> from wingopt import profiles
    >>> k = profiles.step_profile()
    >>> k([0.1, 0.5, 0.9]).round(3).tolist(), k.breakpoints
    ([0.08, 0.03, 0.06], (0.3, 0.7))
    >>> profiles.step_profile(0.02).breakpoints          # smooth steps: no jumps
    ()
    """
    return Stiffness.domains([0.08, 0.03, 0.06], [0.3, 0.7], smoothness=smoothness, name="steps")


# ---------------------------------------------------------------------------- building blocks
def _plateau(s, a, b, w):
    """Smooth box: ~1 on (a, b), ~0 outside, tanh edges of width ``w``."""
    return 0.5 * (np.tanh((s - a) / w) - np.tanh((s - b) / w))


def _gauss(s, c, w):
    return np.exp(-(((s - c) / w) ** 2))


def _tail(s, start, width):
    """1 before ``start``, then a Gaussian decay of width ``width``."""
    return np.where(s > start, np.exp(-(((s - start) / width) ** 2)), 1.0)


def _profile(f, name, **description) -> Stiffness:
    st = Stiffness.from_function(f, name=name)
    st.description.update({"kind": "profile", "name": name, **description})
    st.validated(np.linspace(0.0, 1.0, 2001))
    return st


# ---------------------------------------------------------------------------- Fig. 2(c), 4(b)
def fig2c_nonuniform() -> Stiffness:
    """Fig. 2(c) and 4(b): a smooth asymmetric kappa (stiff anterior peak, milder posterior one).

    ``0.035 + 0.07 g(0.22, 0.14) + 0.04 g(0.75, 0.12)``, g a Gaussian of centre and
    width.  The pinned-pinned rod buckles at F_cr = 0.510 (linearised eigenproblem
    kappa y'' = -F y); the F series of Fig. 2(c) runs F in [0.57, 1], from a low arch
    (chord ~0.77 at F = 0.57) to a tall, leaning wing (chord ~0.03, height ~0.41 at F = 1).

    Examples
    --------
    Straight just below the buckling load, a wing just above it:

    >>> import wingopt
    >>> from wingopt import profiles
    >>> scene = wingopt.Scene(stiffness=profiles.fig2c_nonuniform(), force=0.505)
    >>> round(wingopt.solve(scene, tolerance=1e-6).max_height, 3)
    0.0
    >>> shape = wingopt.solve(scene.replace(force=1.0), tolerance=1e-6)
    >>> shape.success, round(shape.chord, 2), round(shape.max_height, 2)
    (True, 0.03, 0.41)
    """

    def f(s):
        return 0.035 + 0.07 * _gauss(s, 0.22, 0.14) + 0.04 * _gauss(s, 0.75, 0.12)

    return _profile(f, "fig2c nonuniform")


# ---------------------------------------------------------------------------- Fig. 5
_F5_BASE, _F5_PEAK, _F5_EDGE = 0.04, 0.12, 0.03


def fig5_symmetric() -> Stiffness:
    """Fig. 5(a2): symmetric, rather stepwise two-peak kappa with a soft distal region.

    ``0.04 + 0.12 (box(0.05, 0.35) + box(0.65, 0.95))``, tanh edges of width 0.03;
    kappa(s) = kappa(1 - s).  At F = 1 the stable wing is mirror-symmetric about
    s = 1/2 (chord ~0.15, height ~0.44).

    Examples
    --------
    >>> import wingopt
    >>> from wingopt import profiles
    >>> k = profiles.fig5_symmetric()
    >>> print(f"{k(0.2):.2f} {k(0.5):.2f} {k(0.8):.2f}")      # peak, soft distal region, peak
    0.16 0.04 0.16
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), tolerance=1e-6)
    >>> round(shape.chord, 2), round(shape.max_height, 2)
    (0.15, 0.44)
    >>> bool(abs(shape.phi[0] + shape.phi[-1]) < 1e-6)      # mirror image: phi(L) = -phi(0)
    True
    """

    def f(s):
        return _F5_BASE + _F5_PEAK * (
            _plateau(s, 0.05, 0.35, _F5_EDGE) + _plateau(s, 0.65, 0.95, _F5_EDGE)
        )

    return _profile(f, "fig5a symmetric")


def fig5_shifted() -> Stiffness:
    """Fig. 5(b2): the peaks of :func:`fig5_symmetric` shifted towards the anterior end (s = 0).

    Peaks on (0, 0.27) and (0.52, 0.78); the region s > 0.78 behind the second
    peak is soft, and the margin bends sharply there (the posterior bulge).

    Examples
    --------
    >>> import wingopt
    >>> from wingopt import profiles
    >>> k = profiles.fig5_shifted()
    >>> print(f"{k(0.13):.2f} {k(0.4):.2f} {k(0.65):.2f} {k(0.9):.2f}")
    0.16 0.04 0.16 0.04
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), tolerance=1e-6)
    >>> shape.success, round(shape.chord, 2)
    (True, 0.4)
    """

    def f(s):
        return _F5_BASE + _F5_PEAK * (
            _plateau(s, 0.0, 0.27, _F5_EDGE) + _plateau(s, 0.52, 0.78, _F5_EDGE)
        )

    return _profile(f, "fig5b shifted")


def fig5_long_tail() -> Stiffness:
    """Fig. 5(c2): as :func:`fig5_shifted`, but the posterior peak decays smoothly towards s = 1.

    The second peak starts at 0.52, stays flat to 0.72 and then decays as a
    Gaussian of width 0.14 instead of stepping down at 0.78, so the posterior
    region is stiffer and the bulge shrinks.

    Examples
    --------
    Stiffer than :func:`fig5_shifted` behind s = 0.78, so the posterior end turns less:

    >>> import wingopt
    >>> from wingopt import profiles
    >>> print(f"{profiles.fig5_long_tail()(0.9):.3f} {profiles.fig5_shifted()(0.9):.3f}")
    0.063 0.040
    >>> ends = [wingopt.solve(wingopt.Scene(stiffness=f(), force=1.0), tolerance=1e-6).phi[-1]
    ...         for f in (profiles.fig5_long_tail, profiles.fig5_shifted)]
    >>> [round(float(a), 2) for a in ends]
    [-1.24, -1.47]
    """

    def f(s):
        second = _plateau(s, 0.52, 1.5, _F5_EDGE) * _tail(s, 0.72, 0.14)
        return _F5_BASE + _F5_PEAK * (_plateau(s, 0.0, 0.27, _F5_EDGE) + second)

    return _profile(f, "fig5c long tail")


# ---------------------------------------------------------------------------- Fig. 6
def fig6_drosophila_veinless() -> Stiffness:
    """Fig. 6(a2): veinless *D. melanogaster*: similar asymmetric anterior/posterior peaks,
    a soft concave distal dip and a soft posterior end.

    Examples
    --------
    >>> from wingopt import profiles
    >>> k = profiles.fig6_drosophila_veinless()
    >>> print(f"{k(0.15):.3f} {k(0.45):.3f} {k(0.7):.3f} {k(1.0):.3f}")   # peak, dip, peak, end
    0.154 0.031 0.133 0.045
    """

    def f(s):
        return (
            0.045
            + 0.11 * _plateau(s, 0.0, 0.30, 0.05)
            + 0.09 * _plateau(s, 0.58, 0.80, 0.05)
            - 0.015 * _gauss(s, 0.45, 0.08)
        )

    return _profile(f, "fig6a Drosophila veinless")


def fig6_zygaenidae() -> Stiffness:
    """Fig. 6(b2): Zygaenidae: a long stiff anterior (costal) domain, a narrow soft apex.

    Examples
    --------
    >>> from wingopt import profiles
    >>> k = profiles.fig6_zygaenidae()
    >>> print(f"{k(0.2):.3f} {k(0.45):.3f} {k(0.7):.3f}")   # costa, apex, posterior domain
    0.198 0.025 0.114
    """

    def f(s):
        return 0.6 * (
            0.03 + 0.30 * _plateau(s, 0.0, 0.38, 0.04) + 0.16 * _plateau(s, 0.55, 0.90, 0.05)
        )

    return _profile(f, "fig6b Zygaenidae")


def fig6_tortricidae() -> Stiffness:
    """Fig. 6(c2): Tortricidae: two soft spots (apex, tornus) around a stiffer distal stretch,
    giving a broad, truncated distal margin.

    Examples
    --------
    >>> from wingopt import profiles
    >>> k = profiles.fig6_tortricidae()
    >>> print(" ".join(f"{k(s):.3f}" for s in (0.2, 0.37, 0.46, 0.56, 0.72)))
    0.131 0.041 0.064 0.038 0.116
    """

    def f(s):
        return 0.75 * (
            0.035
            + 0.14 * _plateau(s, 0.0, 0.33, 0.04)
            + 0.05 * _plateau(s, 0.40, 0.52, 0.02)
            + 0.12 * _plateau(s, 0.60, 0.85, 0.04)
        )

    return _profile(f, "fig6c Tortricidae")


def fig6_crambidae() -> Stiffness:
    """Fig. 6(d2): Crambidae: a long stiff costa ending in a sharp soft notch (pointed apex),
    a weaker posterior domain.

    Examples
    --------
    >>> from wingopt import profiles
    >>> k = profiles.fig6_crambidae()
    >>> print(f"{k(0.2):.3f} {k(0.43):.3f} {k(0.7):.3f}")   # costa, notch, posterior domain
    0.129 0.029 0.069
    """

    def f(s):
        return 0.46 * (
            0.03
            + 0.25 * _plateau(s, 0.0, 0.40, 0.03)
            - 0.015 * _gauss(s, 0.43, 0.03)
            + 0.12 * _plateau(s, 0.48, 0.85, 0.06)
        )

    return _profile(f, "fig6d Crambidae")


def fig6_eustheniidae() -> Stiffness:
    """Fig. 6(e2): Eustheniidae: very stiff, unequal anterior and posterior domains and a narrow
    soft tip: an elongated, nearly symmetric outline.

    Examples
    --------
    >>> import wingopt
    >>> from wingopt import profiles
    >>> k = profiles.fig6_eustheniidae()
    >>> print(f"{k(0.2):.3f} {k(0.5):.3f} {k(0.8):.3f}")    # anterior, tip, posterior
    0.210 0.014 0.150
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), tolerance=1e-6)
    >>> round(shape.chord, 2), round(shape.max_height, 2)    # narrow and tall
    (0.1, 0.47)
    """

    def f(s):
        return 0.5 * (
            0.02 + 0.40 * _plateau(s, 0.0, 0.43, 0.03) + 0.28 * _plateau(s, 0.56, 1.0, 0.03)
        )

    return _profile(f, "fig6e Eustheniidae")


SPECIES = {
    "drosophila_veinless": fig6_drosophila_veinless,
    "zygaenidae": fig6_zygaenidae,
    "tortricidae": fig6_tortricidae,
    "crambidae": fig6_crambidae,
    "eustheniidae": fig6_eustheniidae,
}

NAMED = {
    "two_bump": two_bump,
    "asymmetric_bump": asymmetric_bump,
    "step_profile": step_profile,
    "fig2c_nonuniform": fig2c_nonuniform,
    "fig5_symmetric": fig5_symmetric,
    "fig5_shifted": fig5_shifted,
    "fig5_long_tail": fig5_long_tail,
    **{f"fig6_{k}": v for k, v in SPECIES.items()},
}


def named(name: str, **kwargs) -> Stiffness:
    """The profile called ``name`` (a key of :data:`NAMED`), e.g. ``named("fig5_shifted")``.

    Examples
    --------
    >>> from wingopt import profiles
    >>> float(profiles.named("fig5_shifted")(0.3)) == float(profiles.fig5_shifted()(0.3))
    True
    >>> profiles.named("no_such_profile")
    Traceback (most recent call last):
    ...
    ValueError: unknown profile name 'no_such_profile'; known: ...
    """
    if not isinstance(name, str):
        raise TypeError(f"name must be a string, got {type(name).__name__}")
    try:
        factory = NAMED[name]
    except KeyError:
        raise ValueError(
            f"unknown profile name {name!r}; known: {', '.join(sorted(NAMED))}"
        ) from None
    return factory(**kwargs)
