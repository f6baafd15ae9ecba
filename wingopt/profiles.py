"""Named stiffness profiles used throughout the paper reproductions and tests.

All are nondimensional (kappa / (F L^2)) on s in [0, 1].  The paper gives its
profiles only as plots; these are hand-constructed to follow its description
(anterior and posterior peaks, a soft distal region), and the problem scripts
assert the shape facts the paper states for them.
"""
from __future__ import annotations

import numpy as np

from .stiffness import Stiffness

__all__ = ["two_bump", "fig5_symmetric", "fig5_shifted", "fig5_long_tail", "step_profile",
           "asymmetric_bump"]


def two_bump(c: float = 1.0, shift: float | None = None) -> Stiffness:
    """The issue's test family ``c (0.01 + 0.05 g(0.2) + 0.05 g(0.8))``, g a Gaussian of width 0.12.

    With ``shift`` set, a second-peak variant: the posterior bump moves to ``shift``.
    """
    second = 0.8 if shift is None else float(shift)
    return Stiffness.gaussian_bumps(0.01, [(0.05, 0.2, 0.12), (0.05, second, 0.12)], scale=c,
                                    name=f"two-bump c={c:g}" + ("" if shift is None else f" shift={second:g}"))


def asymmetric_bump() -> Stiffness:
    """A smooth asymmetric profile used for convergence and benchmark runs."""
    return Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)], name="asymmetric")


def step_profile(smoothness: float = 0.0) -> Stiffness:
    """Three domains (stiff proximal-anterior, soft distal, stiff posterior)."""
    return Stiffness.domains([0.08, 0.03, 0.06], [0.3, 0.7], smoothness=smoothness, name="steps")


def _plateau(s, a, b, w):
    return 0.5 * (np.tanh((s - a) / w) - np.tanh((s - b) / w))


def fig5_symmetric() -> Stiffness:
    """Fig. 5(a2): symmetric two-peak kappa with a soft distal region."""
    def f(s):
        return 0.012 + 0.10 * (_plateau(s, 0.05, 0.30, 0.03) + _plateau(s, 0.70, 0.95, 0.03))
    return Stiffness.from_function(f, name="fig5a symmetric")


def fig5_shifted() -> Stiffness:
    """Fig. 5(b2): the same rather stepwise peaks shifted towards the anterior end (s = 0)."""
    def f(s):
        return 0.012 + 0.10 * (_plateau(s, 0.02, 0.22, 0.03) + _plateau(s, 0.55, 0.75, 0.03))
    return Stiffness.from_function(f, name="fig5b shifted")


def fig5_long_tail() -> Stiffness:
    """Fig. 5(c2): as (b) but the posterior peak has a long, smooth tail towards s = 1."""
    def f(s):
        tail = np.where(s > 0.65, np.exp(-((s - 0.65) / 0.25) ** 2), 1.0)
        return 0.012 + 0.10 * (_plateau(s, 0.02, 0.22, 0.03) + _plateau(s, 0.55, 2.0, 0.03) * tail)
    return Stiffness.from_function(f, name="fig5c long tail")
