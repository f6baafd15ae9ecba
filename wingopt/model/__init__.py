"""Model layer: what a scene is made of.

- :class:`Stiffness` (:mod:`.stiffness`): kappa(s) on [0, L], built from a
  function, samples, Gaussian bumps or domains; :mod:`.profiles` holds the
  paper's named families.
- :class:`Scene` (:mod:`.scene`): stiffness, loads (F or the chord d, pressure
  p), boundary conditions, and the nondimensional map (L = 1, F = 1).
- :class:`Vein` (:mod:`.veins`): a cable from a margin point to an anchor, held
  at a tension.
- :mod:`.energy`: the action as a sum of small terms (``BendingEnergy``,
  ``PinchingWork``, ``PressureWork``, ``VeinWork``); :func:`~.energy.model_terms`
  adds only the terms a scene needs.  The terms are written on the discretisation's
  kinematics (:mod:`wingopt.discretisation`), which they are handed.
"""

from . import profiles
from .energy import BendingEnergy, PinchingWork, PressureWork, model_terms
from .scene import Scene
from .stiffness import Stiffness
from .veins import Vein

__all__ = [
    "Stiffness",
    "Scene",
    "Vein",
    "BendingEnergy",
    "PinchingWork",
    "PressureWork",
    "model_terms",
    "profiles",
]
