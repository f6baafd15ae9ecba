"""Fixed blade area (paper Sec. 2.3).

The nondimensional problem depends only on kappa/(F L^2) and p L/F, so a
solution can be scaled to any margin length L while those combinations are
kept.  Scaling lengths by lam = sqrt(A_target / A) makes the blade area
A_target; then either the force or the stiffness keeps its value:

- ``keep="force"``: F unchanged, kappa -> lam^2 kappa, p -> p / lam;
- ``keep="stiffness"``: kappa unchanged, F -> F / lam^2, p -> p / lam^3.
"""

from __future__ import annotations

import dataclasses
import math

from wingopt._checks import real
from wingopt.results.shape import Shape

__all__ = ["fixed_area"]


def fixed_area(shape, area: float, keep: str = "force"):
    """Rescale a shape (or a list / Series of shapes) to blade area ``area``.

    Parameters
    ----------
    shape : Shape or iterable of Shape
        Solutions with positive blade area.
    area : float
        Target area (> 0) in the units of the output.
    keep : {"force", "stiffness"}
        Which dimensional quantity keeps its value.

    Returns
    -------
    Shape or list of Shape
        ``s, x, y`` scaled by lam, ``kappa``, ``force``, ``pressure`` and the
        energies scaled as described in the module docstring.

    Examples
    --------
    >>> import wingopt
    >>> k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.25, 0.15), (0.04, 0.7, 0.1)])
    >>> shape = wingopt.solve(wingopt.Scene(stiffness=k, force=1.0), 100)
    >>> scaled = wingopt.fixed_area(shape, 0.1)
    >>> round(scaled.area, 12), round(shape.area, 4)
    (0.1, 0.1126)
    >>> round(scaled.length / shape.length, 4)        # same shape, scaled to the area
    0.9425
    """
    if keep not in ("force", "stiffness"):
        raise ValueError(f"keep must be 'force' or 'stiffness', got {keep!r}")
    area = real("area", area, positive=True)
    if not isinstance(shape, Shape):
        return [fixed_area(sh, area, keep) for sh in shape]
    if not shape.area > 0:
        raise ValueError(
            f"shape has blade area {shape.area:.3g}; only a positive area can be rescaled"
        )
    lam = math.sqrt(area / shape.area)
    f = 1.0 if keep == "force" else 1.0 / lam**2  # force factor
    k = lam**2 * f  # kappa factor keeps kappa/(F L^2)
    return dataclasses.replace(
        shape,
        s=shape.s * lam,
        x=shape.x * lam,
        y=shape.y * lam,
        kappa=shape.kappa * k,
        force=shape.force * f,
        pressure=shape.pressure * f / lam,
        chord=shape.chord * lam,
        reaction=shape.reaction * f,
        area=area,
        bending_energy=shape.bending_energy * f * lam,
        action=shape.action * f * lam,
        length=shape.length * lam,
        _internals=dataclasses.replace(shape._internals, scene=None),
    )
