"""Studies over many wings: population comparisons of inferred stiffness, each wing's
envelope carried through, and the tools they stand on.

- :mod:`.synthetic`: margins made by the independent shooting reference, with known kappa;
- :mod:`.wing_profile` and :mod:`.alignment`: a wing's identified profile and the
  junction-alignment tests;
- :mod:`.morphospace`: many profiles at once (PCA of log kappa);
- :mod:`.envelopes`: many wings' envelopes on one stretch grid (:func:`envelope_set`);
- :mod:`.permutation`: the interval-valued max-T permutation test;
- :mod:`.groups`: where groups of wings differ (:func:`compare_groups`);
- :mod:`.common`: whether wings share one profile (:func:`common_profile`);
- :mod:`.domains`: per wing, whether its envelope certifies a domain structure;
- :mod:`.plot`: their figures (matplotlib, loaded with this package, not with ``import wingopt``).
"""

from .common import CommonProfile, common_profile
from .domains import DomainStructure, domain_structure
from .envelopes import EnvelopeSet, envelope_set
from .groups import (
    GroupComparison,
    GroupComparisons,
    compare_groups,
    label_batch_tables,
    read_groups,
)
from .morphospace import Morphospace, morphospace
from .synthetic import synthetic_margin

__all__ = [
    "compare_groups",
    "GroupComparison",
    "GroupComparisons",
    "read_groups",
    "label_batch_tables",
    "common_profile",
    "CommonProfile",
    "envelope_set",
    "EnvelopeSet",
    "domain_structure",
    "DomainStructure",
    "synthetic_margin",
    "morphospace",
    "Morphospace",
]
