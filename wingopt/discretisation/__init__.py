"""Discretisation layer: the midpoint-segment scheme, in one place.

The margin is cut into N straight segments of length h = 1/N with angles
theta_i; nodes are cumulative sums and kappa lives on the joints s_j = j h.
:mod:`.kinematics` declares what an NLP contains (``ModelSpec``), its unknowns
(``Kinematics``: angles only, or lifted with node coordinates) and its
parameters; :mod:`.energy` writes the action on them as a sum of small terms
(``BendingEnergy``, ``PinchingWork``, ``PressureWork``, ``VeinWork``; :func:`~.energy.model_terms`
adds only the terms a scene needs); :mod:`.midpoint` holds the numeric side used by IPOPT, Newton, the
branch search and inference alike: joint stiffness (harmonic dual-cell means at
jumps), node angles, bending moments and the exact discrete first integral.
Richardson extrapolation over N, 2N, 4N is in :mod:`wingopt.forward.richardson`.
"""

from .energy import BendingEnergy, PinchingWork, PressureWork, VeinWork, model_terms
from .kinematics import Kinematics, ModelSpec, Parameters
from .midpoint import joint_stiffness, moments, node_angles, pack, scene_joint_stiffness

__all__ = [
    "ModelSpec",
    "Kinematics",
    "Parameters",
    "joint_stiffness",
    "scene_joint_stiffness",
    "node_angles",
    "moments",
    "pack",
    "BendingEnergy",
    "PinchingWork",
    "PressureWork",
    "VeinWork",
    "model_terms",
]
