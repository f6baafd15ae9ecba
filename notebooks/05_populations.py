# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Populations: where do groups of wings differ, and do they share one profile?
#
# The paper's biological claim is about populations: "the inferred profiles of the bending
# stiffness of different insects are distinct, but all shared a common spatial domain
# structure". A single wing's inference answers what one outline determines: the envelope
# bounds kappa's harmonic mean K_l over stretches of 0.1 L, over every profile that fits the
# outline, and marks the stretches it identifies. This notebook carries those envelopes into
# the two population questions:
#
# 1. `wingopt.compare_groups`: per stretch, the difference of log10 K_l between two groups of
#    wings, with a simultaneous interval and family-wise p-values from a max-T permutation test
#    over the stretches. Each wing's K_l is only known inside its envelope, so a stretch counts
#    as different only when every choice of the wings' K_l inside their envelopes gives a
#    difference of one sign, and the least favourable size of it is extreme among random
#    relabellings of the wings. A stretch a wing's envelope leaves unidentified is missing for
#    that wing.
# 2. `wingopt.common_profile`: is there one profile g(s) inside every wing's envelope (up to a
#    per-wing factor, because the pinching force F is unknown and differs between wings)? Linear
#    programs give the smallest widening of the envelopes that lets all wings share one (the
#    `spread`), the largest subset sharing one with no widening, and where each other wing
#    departs.
#
# Part 1 uses twelve synthetic wings shipped with the tests (their truth is known: six of them
# have kappa doubled on [0.4, 0.6] L). Part 2 runs the study of `problems/populations.py` on the
# shared wing images (14 *Drosophila* photographs, 3 mosquitoes, 3 masks of other orders) when
# they are present.

# %%
import io
import json
import os
import tempfile
import warnings
from pathlib import Path

warnings.filterwarnings("ignore", message="IProgress not found")
import numpy as np
from IPython.display import Image, display

import wingopt
from problems import wings_dir
from wingopt.studies import EnvelopeSet, domain_structure

SMALL = os.environ.get("WINGOPT_SMALL") == "1"      # CI runs fewer real wings


def shipped(name: str) -> Path:
    """tests/data/<name> of this checkout (the notebook runs from notebooks/)."""
    for base in (Path.cwd(), *Path.cwd().parents):
        if (base / "tests" / "data" / name).exists():
            return base / "tests" / "data" / name
    raise FileNotFoundError(f"tests/data/{name} not found above the working directory")


def show(fig):
    """Display a matplotlib Figure of wingopt's plot methods (drawn off screen) as a PNG."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    display(Image(buf.getvalue()))


wings = json.loads(shipped("populations_wings.json").read_text())["wings"]
es = EnvelopeSet([f"{w['group']}_{w['index']}" for w in wings], wings[0]["s"], wings[0]["length"],
                 np.array([w["lower"] for w in wings]), np.array([w["upper"] for w in wings]),
                 np.array([w["identified"] for w in wings], bool))
groups = [w["group"] for w in wings]
print(f"{es.n} synthetic wings ({groups.count('null')} null, {groups.count('x2')} with kappa x2 on "
      f"[0.4, 0.6] L), {es.s.size} stretches of {es.length:g} L")

# %% [markdown]
# ## 1. Two synthetic groups
#
# `profile=False` compares the levels of kappa / (F L^2); here every wing has F = 1, so a level
# difference is a stiffness difference. The default `profile=True` removes each wing's
# (width-weighted) mean over the compared stretches first: that is what to do with real wings,
# where F differs between wings and is unknown. Removing the mean costs resolution: the mean of
# an envelope is itself an interval, and under the least favourable rule its width adds to
# every stretch. Only the stretches with centres in [0.1, 0.9] are compared: the envelope
# carries no guarantee at the hinges.

# %%
level = wingopt.compare_groups(es, groups, reference="null", profile=False)
shape = wingopt.compare_groups(es, groups, reference="null")
print(level.message)
print(shape.message)
show(level.plot(title="kappa x2 on [0.4, 0.6] L against the null group: levels"))

# %% [markdown]
# Left: the thick bar is every value the difference of the group means takes over the
# envelopes; the thin line is the simultaneous 95 % interval; red stars mark the stretches
# that differ at family-wise alpha = 0.05. Right: every wing's envelope on the compared
# stretches and each group's mean interval. With six wings per group all 924 splits are
# enumerated, so the p-values are exact.
#
# The common profile of the same wings: the six doubled wings cannot share one profile with
# the six others without widening their envelopes, and the split should follow the groups.

# %%
cp = wingopt.common_profile(es)
print(cp.message)
print("members:", ", ".join(cp.members))
show(cp.plot())

# %% [markdown]
# ## 2. The shared wings
#
# `problems.populations.run` infers every image's envelope (cached in its output folder), then
# answers the three questions of the study: do the *Drosophila* share one profile, and with
# what spread (and across orders); with `profile=True`, which stretches of the mosquitoes and
# of the other orders differ from *Drosophila*; and, per wing, does its envelope certify the
# paper's domain structure (anterior 0.1-0.4 L and posterior 0.6-0.9 L stretches stiffer than a
# distal one, 0.4-0.6 L)?

# %%
from problems import populations  # noqa: E402

shared = wings_dir()
real = None
if shared.is_dir():
    # the envelopes are cached there: WINGOPT_POPULATIONS_OUT reuses an earlier run's folder
    out = Path(os.environ.get("WINGOPT_POPULATIONS_OUT") or tempfile.mkdtemp(prefix="populations_"))
    real = populations.run(out=out)
    for key, c in real["common"].items():
        print(f"common profile, {key}: {len(c.members)} of {len(c.names)} share one with no "
              f"widening; spread {c.spread:.3f} decade")
    for c in (real["compare"].comparisons.values() if hasattr(real["compare"], "comparisons")
              else [real["compare"]]):
        print(c.message)
    print(real["domains"].message)
else:
    print("no shared wing images (problems.wings_dir()): part 2 is skipped")

# %%
if real is not None:
    show(real["common"]["drosophila, profile"].plot(
        title="Drosophila: envelopes with each wing's offset removed, and the shared profiles"))
    show(real["compare"].plot(title="against Drosophila, profile=True"))

# %% [markdown]
# Reading the answer (the guide `docs/guides/populations.md` states it for the full set): the
# *Drosophila* envelopes, each shifted by its own factor, overlap almost everywhere: a stiff
# anterior stretch, a soft distal one near 0.45 L, a stiff one near 0.65 L and a soft one near
# 0.85 L. Across orders the spread grows. With three wings per order the comparisons can say
# little, but the mosquitoes' distal stretch (0.45 L) is softer and their stretch at 0.85 L
# stiffer than the *Drosophila* ones, relative to each wing's level, for every choice inside
# the envelopes; the other orders differ on none of the stretches their envelopes let us test.
# The domain structure is certified wing by wing from each envelope, without any population
# model.
#
# ## Checks
#
# The notebook fails if the doubled stretch is not found by the level comparison, if a
# stretch farther than one resolution length from it is flagged, if the common profile's
# members mix the two synthetic profiles, or if the real-wing study does not run.

# %%
hit = np.isin(np.round(level.s, 2), [0.45, 0.55])
far = (level.s < 0.3) | (level.s > 0.7)
assert level.success and level.significant[hit].any(), level.message
assert not level.significant[far].any(), level.message
assert len({m.split("_")[0] for m in cp.members}) == 1 and cp.fraction < 1, cp.message
ds = domain_structure(es)
assert ds.count("certified") + ds.count("refuted") + ds.count("undetermined") == es.n
if real is not None:
    c = real["common"]["drosophila, profile"]
    assert c.success and np.isfinite(c.spread), c.message
    assert real["domains"].count("certified") >= 1, real["domains"].message
