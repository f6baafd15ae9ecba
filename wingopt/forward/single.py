"""One discrete solve at one resolution N (the midpoint scheme), without accuracy control.

Load control without a start searches for the stable wing (:mod:`.branches`);
otherwise IPOPT solves from the given start (or from a plain arc of the right
chord under displacement control).
"""

from __future__ import annotations

from ..discretisation.midpoint import joint_stiffness, pack
from ..model.scene import NondimensionalScene, Scene, nondimensional_of
from ..results.shape import Shape
from ..solvers.ipopt import get_nlp
from ..solvers.options import SolverOptions
from .assemble import arc_guess, initial_angles, make_shape, model_spec
from .branches import find_wing

__all__ = ["solve_midpoint"]


def solve_midpoint(
    scene: Scene,
    segments: int,
    *,
    initial=None,
    options: SolverOptions | None = None,
    stability: bool = True,
    nd: NondimensionalScene | None = None,
) -> Shape:
    """The midpoint-scheme equilibrium on ``segments`` segments (validated by the caller).

    ``nd`` is ``scene.nondimensional()`` when the caller has it (a solve nondimensionalises its
    scene once).
    """
    options = options or SolverOptions()
    nd = nondimensional_of(scene, nd)
    if initial is None and nd.control == "load":
        return find_wing(scene, segments, options=options, nd=nd)
    kappa_j = joint_stiffness(nd, segments)
    spec = model_spec(nd, segments)
    nlp = get_nlp(spec, options)
    theta0 = (
        arc_guess(nd, segments)
        if initial is None
        else initial_angles(initial, segments, scene.length)
    )
    raw = nlp.solve(theta0, pack(nd, kappa_j))
    return make_shape(raw, nd, scene, kappa_j, stability=stability, nlp=nlp)
