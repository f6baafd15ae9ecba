"""Independent references: code paths that share nothing with the discretisation.

Elliptic closed forms for the uniform elastica, solve_ivp shooting on the
first-integral form, the paper's explicit Euler shooting, and scipy's
``solve_bvp`` as the peer.  Tests and benchmarks check wingopt against these.

Model (nondimensional, L = 1).  The tangent angle ``phi(s)`` gives
``r(s) = int_0^s (cos phi, sin phi)``, ``r(0) = 0`` and the chord runs along +x to
``r(1) = (d, 0)``.  With pinching force ``F``, blade pressure ``p`` and the
vertical end reaction ``lam`` (multiplier of ``y(1) = 0``), equilibria solve

    (kappa phi')' = -F sin phi + lam cos phi + p u.(r - c),   c = r(1)/2,

which integrates once (the "first integral", ``M0 = kappa(0) phi'(0)``)

    kappa phi' = M0 - F y + lam x + (p/2) (|r - c|^2 - |c|^2).

Modules
-------
- :mod:`.elliptic` -- :func:`elliptic_uniform`, :func:`elliptic_alpha_for_force`:
  the closed-form uniform elastica (pinned-pinned, first mode).
- :mod:`.shooting` -- :func:`shoot` (``solve_ivp`` + ``brentq``/``root``; pinned or
  clamped ends, load or displacement control, pressure; accepts a
  :class:`wingopt.Scene`) and :func:`shoot_all_pinned` (every pinned-pinned
  equilibrium with ``phi(0)`` in ``(0, 2 pi)``).
- :mod:`.euler` -- :func:`euler_shooting`: the paper's explicit Euler on
  ``kappa phi'' + kappa' phi' = -F sin phi`` with a search on ``phi(0)``.
- :mod:`.bvp` -- :func:`bvp_peer`: ``scipy.integrate.solve_bvp`` on the
  pinned-pinned problem; :func:`bvp_scene_peer`: the same on a
  :class:`wingopt.Scene` with pressure and pinned or clamped ends.
- :mod:`.veins` -- :func:`shoot_veins`: shooting with vein forces (the shear form, restarted at
  each junction, the junctions as unknowns), pinned-pinned load control.
- :mod:`.errors` -- :func:`max_shape_error`.
- :mod:`.solution` -- :class:`ReferenceSolution`, the result of the numerical
  solvers (:class:`EllipticSolution` is the closed form's).
- private: ``_common`` (stiffness wrapper, checks, root scans),
  ``_first_integral`` (the shooting ODE and result builder), ``_pinned`` (the
  one-dimensional pinned-pinned scan).

Every result is a frozen dataclass with ``success``, ``status``
(:class:`wingopt.Status`: ``SUCCESS`` or ``NOT_CONVERGED``), ``message``,
``nfev``, ``wall_time`` and ``sample(s) -> (x, y, phi)``.  End conditions use
the :class:`wingopt.Scene` names ``"pinned"`` and ``"clamped"``.
"""

from .bvp import bvp_peer, bvp_scene_peer
from .elliptic import EllipticSolution, elliptic_alpha_for_force, elliptic_uniform
from .errors import max_shape_error
from .euler import euler_shooting
from .shooting import shoot, shoot_all_pinned
from .solution import ReferenceSolution
from .veins import shoot_veins

__all__ = [
    "EllipticSolution",
    "ReferenceSolution",
    "bvp_peer",
    "bvp_scene_peer",
    "elliptic_alpha_for_force",
    "elliptic_uniform",
    "euler_shooting",
    "max_shape_error",
    "shoot",
    "shoot_all_pinned",
    "shoot_veins",
]
