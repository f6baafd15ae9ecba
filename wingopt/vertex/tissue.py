"""Cell tissue of the wing blade: construction, topology and T1 transitions.

A :class:`Tissue` is a planar polygonal cell mesh stored as plain numpy arrays:

- ``positions`` (n_vertices, 2): vertex coordinates;
- ``face_offsets`` (n_faces + 1,) and ``face_vertices`` (n_half_edges,): the
  counter-clockwise vertex loop of face ``f`` is
  ``face_vertices[face_offsets[f]:face_offsets[f + 1]]``.  Half-edge ``h`` runs
  from ``face_vertices[h]`` to the next vertex of the same loop and belongs to
  the face ``half_edge_face[h]``;
- ``margin`` (n_margin,): the vertex ids of the margin, an ordered boundary path
  from the hinge at margin coordinate s = 0 to the hinge at s = 1;
- ``proximal`` (n_vertices,) bool: vertices constrained to the proximal line
  y = 0 (the straight proximal boundary, both hinges included).

Units: lengths in sqrt(A0) (A0 the preferred cell area).  The tissue is built
by :func:`build_tissue` from a margin curve: Voronoi cells of Lloyd-relaxed
seeds, clipped to the region between the margin and the proximal line so that
every boundary vertex lies on the outline.

The code lives in layers, all re-exported here:

- :mod:`.mesh`: :class:`Tissue`, the data structure;
- :mod:`.outlines`: the margin outlines (:func:`semicircle_outline`,
  :func:`elastica_outline`, :func:`outline_from_solution`);
- :mod:`.construction`: :func:`build_tissue` (Voronoi cells and Lloyd relaxation);
- :mod:`.topology`: T1 transitions (:func:`t1_transition`, :func:`find_short_edges`,
  :func:`t1_eligible_edges`).
"""

from .construction import build_tissue
from .mesh import Tissue
from .outlines import elastica_outline, outline_from_solution, semicircle_outline
from .topology import find_short_edges, t1_eligible_edges, t1_transition

__all__ = [
    "Tissue",
    "build_tissue",
    "semicircle_outline",
    "elastica_outline",
    "outline_from_solution",
    "t1_transition",
    "find_short_edges",
    "t1_eligible_edges",
]
