"""wingopt: mechanics of insect wing margins (Ishimoto & Sugimura).

The margin is a planar elastic rod of length L with bending stiffness kappa(s),
pinched at its ends by a force F along the chord, optionally loaded by a blade
pressure p.  Equilibria solve

    (kappa phi')' = -F sin(phi) + p u.(r - r(L)/2).

Nondimensional units: L = 1, F = 1 (kappa means kappa/(F L^2), p means p L/F).

Layers, each a subpackage (lower layers never import higher ones):

- :mod:`wingopt.model`: Stiffness, Scene, energy terms, profiles;
- :mod:`wingopt.discretisation`: the midpoint-segment scheme;
- :mod:`wingopt.solvers`: SolverOptions, IPOPT NLPs, Newton, stability;
- :mod:`wingopt.results`: Shape and the shared Status contract;
- :mod:`wingopt.forward`: solve, branches, continuation, accuracy;
- :mod:`wingopt.inverse`: contours, kappa inference, tension;
- :mod:`wingopt.references`: independent oracles and peers;
- :mod:`wingopt.vertex`: the hybrid cell vertex model;
- :mod:`wingopt.io`, :mod:`wingopt.cli`.

:mod:`wingopt.caches` is the one registry of caches (emptied by :func:`clear_caches`),
:mod:`wingopt.threads` limits the BLAS thread pools where work starts (the CLI, batch workers)
and :mod:`wingopt.plotting` draws results.

The paper's figures are the problem scripts of the package :mod:`problems`, installed
beside :mod:`wingopt` (``wingopt reproduce`` runs them).
"""

import importlib
import logging

from ._gc import loading as _loading

with _loading():  # in the wingopt command's process: no collection over them (wingopt._gc)
    from .forward import (
        Diagram,
        Series,
        SolveError,
        clear_caches,
        diagram,
        equilibria,
        fixed_area,
        series,
        solve,
    )
    from .inverse import StiffnessEstimate, infer_stiffness, pressure_interval
    from .inverse.junctions import Junctions, junctions
    from .model import Scene, Stiffness, Vein, profiles
    from .results import Shape, Status
    from .solvers import SolverOptions

logging.getLogger(__name__).addHandler(logging.NullHandler())

#: Names loaded on first use (the studies over many wings: their modules import matplotlib,
#: scipy's LP solvers and the junction profiles' scipy.signal).
_LAZY = {
    "compare_groups": "wingopt.studies",
    "GroupComparison": "wingopt.studies",
    "common_profile": "wingopt.studies",
    "CommonProfile": "wingopt.studies",
    "morphospace": "wingopt.studies.morphospace",
    "Morphospace": "wingopt.studies.morphospace",
}


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'wingopt' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "Stiffness",
    "Scene",
    "Vein",
    "SolverOptions",
    "Shape",
    "Status",
    "Series",
    "SolveError",
    "StiffnessEstimate",
    "solve",
    "equilibria",
    "series",
    "fixed_area",
    "infer_stiffness",
    "pressure_interval",
    "profiles",
    "clear_caches",
    "diagram",
    "Diagram",
    "morphospace",
    "Morphospace",
    "junctions",
    "Junctions",
    "compare_groups",
    "GroupComparison",
    "common_profile",
    "CommonProfile",
]
__version__ = "0.1.0"
