"""Shared test helpers: independent shooting references seeded from a wingopt shape."""

import numpy as np

from wingopt import references as ref


def max_error(shape, sol):
    x, y, _ = sol.sample(np.asarray(shape.s) / shape.length)
    return float(np.max(np.hypot(shape.x - x * shape.length, shape.y - y * shape.length)))


def reference_for(shape, scene, **kw):
    """Shoot the same scene, seeded with the shooting parameters read off ``shape``."""
    nd = scene.nondimensional()
    guess = {
        "phi0": float(shape.phi[0]),
        "force": shape.force / scene.force,
        "reaction": shape.reaction / scene.force,
        "chord": shape.chord / scene.length,
        "moment": 0.0,
    }
    if nd.start == "clamped":
        h = 1.0 / shape.segments
        guess["moment"] = (
            2
            * (shape.kappa[0] / (scene.force * scene.length**2))
            * (shape.segment_angle[0] - nd.start_angle)
            / h
        )
    sol = ref.shoot(
        nd.stiffness,
        force=nd.force,
        pressure=nd.pressure,
        chord=nd.chord,
        start=nd.start,
        end=nd.end,
        start_angle=nd.start_angle,
        end_angle=nd.end_angle,
        guess=guess,
        **kw,
    )
    if not sol.success and nd.pinned_pinned and nd.pressure == 0 and nd.chord is None:
        # reference.shoot's coarse RK4 scan (181 angles) can lose the bracket of a root next to a
        # jump ("every bracket lost its sign change"); the finer exhaustive scan finds it
        roots = [r for r in ref.shoot_all_pinned(nd.stiffness, nd.force) if r.success]
        if roots:
            sol = min(roots, key=lambda r: abs(r.phi0 - guess["phi0"]))
    return sol
