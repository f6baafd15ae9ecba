"""Veins as force generators: a cable from a margin point to an anchor.

A vein meets the margin at arc length s_v and runs to its proximal end, the
anchor b (coordinates with the anterior hinge at the origin and the chord
along +x).  Held at tension t >= 0 it adds

    t |r(s_v) - b|

to the action (load control: S = E_bend + F x(L) - p A + sum_v t_v |r(s_v) - b_v|),
a conservative point force f = -t (r_v - b) / |r_v - b| on the margin at s_v,
pulling it towards b.  With pinned ends the moment balance of [s, L] about r(s)
gives the first integral (d = x(L), H the Heaviside step)

    kappa phi' = lam (d - x) - F y + p G + sum_v H(s_v - s) [(x_v - x) f_y - (y_v - y) f_x],

with lam = -sum_v (x_v f_y - y_v f_x) / d from the pinned start: kappa phi' is
continuous at s_v and its slope (the shear) jumps there.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from wingopt._checks import real

__all__ = ["Vein"]


@dataclass(frozen=True)
class Vein:
    """A vein pulling the margin point at arc length ``s`` towards ``anchor``.

    Parameters
    ----------
    s : float
        Arc length of the vein's junction with the margin, from the anterior
        hinge, in the scene's length unit (0 < s < L; the scene checks s < L).
    anchor : (float, float)
        The vein's proximal end b = (x, y), in the scene's length unit, with the
        anterior hinge at the origin and the chord along +x.
    tension : float
        Cable tension t >= 0, in the scene's force unit (nondimensional: t / F).
        t = 0 is a vein that does not pull.

    Examples
    --------
    >>> import wingopt
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> vein = wingopt.Vein(s=0.5, anchor=(0.15, 0.0), tension=0.1)
    >>> scene = wingopt.Scene(stiffness=k, force=1.0, veins=(vein,))
    >>> shape = wingopt.solve(scene, tolerance=1e-4)
    >>> shape.success, round(shape.chord, 3)
    (True, 0.263)
    """

    s: float
    anchor: tuple
    tension: float = 0.0

    def __post_init__(self):
        s = real("s", self.s)
        if s <= 0:
            raise ValueError(
                f"s must be > 0 (the arc length of the vein's junction, inside the margin), got {s}"
            )
        object.__setattr__(self, "s", s)
        a = self.anchor
        if isinstance(a, (list, tuple)):
            seq = list(a)
        elif isinstance(a, np.ndarray) and a.ndim == 1:
            seq = a.tolist()
        else:
            raise TypeError(f"anchor must be a pair (x, y) of real numbers, got {type(a).__name__}")
        if len(seq) != 2:
            raise ValueError(f"anchor must be a pair (x, y), got {len(seq)} values")
        for v in seq:
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
                raise TypeError(f"anchor must be a pair (x, y) of real numbers, got an entry {v!r}")
        ax, ay = (float(v) for v in seq)
        if not (math.isfinite(ax) and math.isfinite(ay)):
            raise ValueError(f"anchor must be finite, got ({ax!r}, {ay!r})")
        object.__setattr__(self, "anchor", (ax, ay))
        t = real("tension", self.tension)
        if t < 0:
            raise ValueError(f"tension must be >= 0 (a cable pulls, it cannot push), got {t}")
        object.__setattr__(self, "tension", t)

    def scaled(self, length: float, force: float) -> Vein:
        """The same vein with lengths divided by ``length`` and the tension by ``force``.

        Examples
        --------
        >>> import wingopt
        >>> wingopt.Vein(s=1.0, anchor=(0.4, 0.2), tension=0.5).scaled(2.0, 4.0)
        Vein(s=0.5, anchor=(0.2, 0.1), tension=0.125)
        """
        return Vein(
            s=self.s / length,
            anchor=(self.anchor[0] / length, self.anchor[1] / length),
            tension=self.tension / force,
        )

    def describe(self) -> dict:
        """JSON-friendly summary."""
        return {"s": self.s, "anchor": list(self.anchor), "tension": self.tension}
