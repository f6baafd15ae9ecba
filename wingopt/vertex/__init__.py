"""Hybrid model: a cell vertex model of the wing blade bounded by a bending-stiff margin.

Paper Sec. 4 and Fig. 10.  Energy (units K A0^2, lengths sqrt(A0))::

    E = sum_cells K/2 (A - A0)^2 + Gamma/2 P^2 + sum_edges Lambda l
        + sum_margin kappa_i (1 - t_{i-1}.t_i)

- :mod:`.tissue`: :class:`Tissue` (plain arrays, :mod:`.mesh`), :func:`build_tissue`
  (Lloyd-relaxed Voronoi cells clipped to the margin outline, :mod:`.construction`;
  outlines in :mod:`.outlines`), T1 transitions (:mod:`.topology`);
- :mod:`.energy`: :class:`VertexParameters` (default Farhadifar case I),
  :func:`margin_stiffness`, :class:`Energy` (numpy kernel and CasADi expression);
- :mod:`.relax`: :func:`relax_dynamics` (overdamped, adaptive step) and
  :func:`relax_ipopt` (quasi-static, exact sparse Hessian), both with T1s.

The paper used the vertex-model parameters of Fig. 10 of Ishimoto & Morishita
(2014), which we could not obtain; Farhadifar et al. (2007) case I
(Lambda/(K A0^{3/2}) = 0.12, Gamma/(K A0) = 0.04) stands in for them.
"""

from .energy import Energy, VertexParameters, check_gradient, margin_stiffness
from .relax import RelaxResult, apply_t1s, free_mask, max_force, relax_dynamics, relax_ipopt
from .tissue import (
    Tissue,
    build_tissue,
    elastica_outline,
    find_short_edges,
    outline_from_solution,
    semicircle_outline,
    t1_eligible_edges,
    t1_transition,
)

__all__ = [
    "Tissue",
    "build_tissue",
    "semicircle_outline",
    "elastica_outline",
    "outline_from_solution",
    "t1_transition",
    "find_short_edges",
    "t1_eligible_edges",
    "VertexParameters",
    "Energy",
    "margin_stiffness",
    "check_gradient",
    "RelaxResult",
    "relax_dynamics",
    "relax_ipopt",
    "free_mask",
    "max_force",
    "apply_t1s",
]
