"""Model layer: what a scene is made of.

- :class:`Stiffness` (:mod:`.stiffness`): kappa(s) on [0, L], built from a
  function, samples, Gaussian bumps or domains; :mod:`.profiles` holds the
  paper's named families.
- :class:`Scene` (:mod:`.scene`): stiffness, loads (F or the chord d, pressure
  p), boundary conditions, and the nondimensional map (L = 1, F = 1) to a
  :class:`NondimensionalScene`, the solvers' own type.
- :class:`Vein` (:mod:`.veins`): a cable from a margin point to an anchor, held
  at a tension.

The discretised action, a sum of small terms written on the midpoint kinematics, lives one
layer up, in :mod:`wingopt.discretisation.energy`; ``wingopt.model.BendingEnergy`` and its
siblings still import from here, with a DeprecationWarning.
"""

import importlib
import warnings

from . import profiles
from .scene import NondimensionalScene, Scene
from .stiffness import Stiffness
from .veins import Vein

__all__ = [
    "Stiffness",
    "Scene",
    "NondimensionalScene",
    "Vein",
    "profiles",
]

#: The energy terms that moved to :mod:`wingopt.discretisation.energy`.
MOVED = ("BendingEnergy", "PinchingWork", "PressureWork", "model_terms")


def __getattr__(name):
    if name in MOVED:
        warnings.warn(
            f"wingopt.model.{name} moved to wingopt.discretisation.{name}",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(importlib.import_module("wingopt.discretisation.energy"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
