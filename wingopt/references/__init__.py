"""Independent references: code paths that share nothing with the discretisation.

Elliptic closed forms for the uniform elastica, solve_ivp shooting on the
first-integral form, the paper's explicit Euler shooting, and scipy's
``solve_bvp`` as the peer.  Tests and benchmarks check wingopt against these.
"""
from ._all import (ReferenceSolution, bvp_peer, elliptic_alpha_for_force, elliptic_uniform,
                   euler_shooting, max_shape_error, shoot, shoot_all_pinned)

__all__ = ["ReferenceSolution", "shoot", "shoot_all_pinned", "euler_shooting", "bvp_peer",
           "elliptic_uniform", "elliptic_alpha_for_force", "max_shape_error"]
