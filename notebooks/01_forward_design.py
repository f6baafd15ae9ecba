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
# # Forward design: from a stiffness profile to a wing margin
#
# The wing margin is modelled as a thin elastic rod of length L pinned at the two hinges
# and pinched by a force F along the chord. Its bending stiffness kappa(s) may vary along
# the arc length s. The shape it takes is an equilibrium of
#
# $$(\kappa \phi')' = -F \sin\phi ,$$
#
# with phi the angle of the margin to the chord. Everything here is nondimensional: L = 1,
# F = 1, so kappa means kappa / (F L^2). Only the ratio kappa / F enters the shape.
#
# This notebook walks through the forward direction a designer takes:
#
# 1. choose kappa(s) and solve for the stable wing (`wingopt.solve`), and check it against
#    an independent integrator;
# 2. see how the shape moves when stiffness moves along the margin;
# 3. list every equilibrium of one profile (`wingopt.equilibria`): a margin can have more
#    than one shape under the same load;
# 4. follow those shapes as the force changes (`wingopt.diagram`, a bifurcation diagram);
# 5. add a vein pulling on the margin (`wingopt.Vein`, `Scene(veins=...)`).
#
# What it does not do: it says nothing about real wings (see the inference notebooks),
# and the rod model ignores the blade's own elasticity, the hinge's structure and
# dynamics.

# %%
import os
import warnings

warnings.filterwarnings("ignore", message="IProgress not found")   # tqdm without ipywidgets
import matplotlib.pyplot as plt
import numpy as np

import wingopt
from wingopt import Scene, Stiffness, Vein
from wingopt.references import shoot, shoot_veins

SMALL = os.environ.get("WINGOPT_SMALL") == "1"      # CI runs a smaller diagram
plt.rcParams.update({"figure.dpi": 90, "font.size": 9, "axes.titlesize": 9})

# %% [markdown]
# ## 1. One profile, one wing
#
# A profile with a stiff stretch near the anterior hinge (s = 0.2) and a softer one near the
# posterior hinge (s = 0.75), on a base stiffness of 0.05. `tolerance=1e-6` asks for a shape
# within 1e-6 L of the continuum solution: the solver picks its own resolution and says
# what error it reached.

# %%
kappa = Stiffness.gaussian_bumps(0.05, [(0.08, 0.2, 0.12), (0.06, 0.75, 0.12)])
scene = Scene(stiffness=kappa, force=1.0)
wing = wingopt.solve(scene, tolerance=1e-6)
print(wing.success, wing.status.name, "|", wing.message)
print(f"branch {wing.branch}, stable {wing.stable}, chord {wing.chord:.4f} L, "
      f"blade area {wing.area:.4f} L^2, error estimate {wing.error_estimate:.1e} L")

# %% [markdown]
# **Check against an independent code path.** `wingopt.references.shoot` integrates the
# same equation with scipy's `solve_ivp` and shoots on the hinge angle phi(0); it shares no
# code with the discretisation the solver uses.

# %%
phi0 = float(np.arctan2(wing.y[1] - wing.y[0], wing.x[1] - wing.x[0]))
ref = shoot(kappa, force=1.0, guess={"phi0": phi0})
xr, yr, _ = ref.sample(wing.s)
shooting_gap = float(np.max(np.hypot(xr - wing.x, yr - wing.y)))
print(f"largest distance between the solver's wing and the shooting reference: {shooting_gap:.1e} L")

# %%
s = np.linspace(0, 1, 401)
fig, (a0, a1) = plt.subplots(1, 2, figsize=(9, 3.2))
a0.plot(s, kappa(s), "k")
a0.set(xlabel="arc length s / L", ylabel="kappa / (F L^2)", title="the stiffness profile")
xf, yf, _ = ref.sample(np.linspace(0, 1, 400))
a1.plot(xf, yf, "k-", lw=1, label="shooting reference")
a1.plot(wing.x, wing.y, "o", color="tab:blue", ms=3.5, label=f"wingopt.solve ({wing.segments} segments)")
a1.plot([0, wing.chord], [0, 0], "s", color="0.3", ms=5, label="hinges")
a1.set(xlabel="x / L", ylabel="y / L", title="the stable wing at F = 1")
a1.set_aspect("equal")
a1.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5), frameon=False)
fig.tight_layout()

# %% [markdown]
# ## 2. Moving stiffness along the margin
#
# The same stiff bump placed at four positions along the margin. Where the margin is stiff
# it bends less and stays straighter; the soft stretches take up the curvature. This is
# the design lever: kappa(s) sets where the margin bends. A bump at s and one at 1 - s give
# mirror-image wings (the hinges swap roles). These solves use a fixed 200 segments, so the
# curves are smooth.

# %%
fig, ax = plt.subplots(1, 2, figsize=(10, 3.4), width_ratios=(1, 1.3))
centres = (0.2, 0.4, 0.6, 0.8)
colours = plt.cm.viridis(np.linspace(0, 0.9, len(centres)))
bump_wings = []
for c, col in zip(centres, colours):
    k = Stiffness.gaussian_bumps(0.04, [(0.1, c, 0.1)])
    sh = wingopt.solve(Scene(stiffness=k, force=1.0), segments=200)
    bump_wings.append(sh)
    ax[0].plot(s, k(s), color=col, label=f"bump at s = {c}")
    ax[1].plot(sh.x, sh.y, color=col, label=f"bump at {c}: chord {sh.chord:.2f} L, {sh.status.name}")
ax[0].set(xlabel="s / L", ylabel="kappa / (F L^2)", title="four profiles")
ax[0].legend(fontsize=7)
ax[1].set(xlabel="x / L", ylabel="y / L", title="their stable wings")
ax[1].set_aspect("equal")
ax[1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5), frameon=False)
fig.tight_layout()

# %% [markdown]
# ## 3. Every equilibrium of one profile
#
# Under the same load a margin can rest in more than one shape. `wingopt.equilibria` scans
# the hinge angle, polishes every root and classifies each equilibrium as stable or
# unstable. The *inverted* rod (folded back over its hinge) and the *straight* rod are
# mathematical equilibria, not wings. `two_bump(3)` is a profile with two stiff stretches
# at three times the base stiffness; at F = 1 it has one stable margin equilibrium and two
# unstable ones, mirror images of each other under swapping the hinges (the profile is
# symmetric). Shapes that are mirror images across the chord (y -> -y) are listed once. These
# margins cross themselves (negative chord: the hinges are pulled past each other), so
# wingopt labels them `looped`, not `wing`: a real wing margin does not cross itself. From
# `two_bump(3.5)` on, the stable equilibrium at F = 1 is an upright, simple wing.

# %%
two_bump = wingopt.profiles.two_bump(3.0)
scene3 = Scene(stiffness=two_bump, force=1.0)
found = wingopt.equilibria(scene3)
for e in found:
    print(f"{e.branch:9s} stable={e.stable!s:5s} unstable directions={e.unstable_directions} "
          f"action={e.action:+.4f} chord={e.chord:+.3f}")
MARGINS = ("wing", "looped")  # the bent equilibria (not the straight or inverted rod)
wings_found = [e for e in found if e.branch in MARGINS]

# %%
fig, ax = plt.subplots(figsize=(7, 3.2))
for e in wings_found:
    ax.plot(e.x, e.y, "-" if e.stable else "--", lw=2 if e.stable else 1.2,
            label=f"{'stable' if e.stable else 'unstable'} {e.branch}, action {e.action:.4f}")
ax.set(xlabel="x / L", ylabel="y / L", title="the bent equilibria of two_bump(3) at F = 1 (loops)")
ax.set_aspect("equal")
ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5), frameon=False)
fig.tight_layout()

# %% [markdown]
# ## 4. The bifurcation diagram in F
#
# `wingopt.diagram` follows every branch of equilibria as the force changes (pseudo-arclength
# continuation through folds), marks where stability changes (folds and branch points) and
# draws small insets of the shapes. Solid lines are stable, dashed unstable. The y axis is
# the hinge angle phi(0). The diagram and the equilibrium list are two routes to the same
# solutions: at F = 1 the diagram's branches cross at the shapes `equilibria` found.

# %%
F_range = (0.8, 1.2) if SMALL else (0.6, 1.4)
diag = wingopt.diagram(scene3, "force", F_range, segments=40)
print(diag)
for p in diag.points:
    print(f"{p.kind} at F = {p.value:.4f} on branch {p.branch}")
fig, ax = plt.subplots(figsize=(7, 4.6))
diag.plot("phi0", ax=ax, exclude=("inverted",), insets=list(range(min(3, len(diag.points)))))
fig.tight_layout()

# %%
at_one = diag.solutions_at(1.0)
wing_angles = sorted(float(np.degrees(sh.phi[0])) for _, sh in at_one if sh.branch in MARGINS)
listed = sorted(float(np.degrees(e.phi[0])) for e in wings_found)
print("phi(0) of the bent equilibria at F = 1, diagram:    ", np.round(wing_angles, 2))
print("phi(0) of the bent equilibria at F = 1, equilibria: ", np.round(listed, 2))

# %% [markdown]
# ## 5. A vein pulling on the margin
#
# A vein is modelled as a cable from the margin point r(s_v) to an anchor b at tension t:
# a point force that pulls the margin towards the anchor. Here two veins join the margin at
# s = 0.3 and 0.55 with anchors near the chord. The margin is pulled in at the junctions and
# the curvature changes there (the bending moment's slope jumps at each junction).
# `wingopt.references.shoot_veins` is again an independent integrator (restarted at each
# junction) to check the solve.

# %%
veins = (Vein(s=0.3, anchor=(0.15, 0.05), tension=0.1), Vein(s=0.55, anchor=(0.3, 0.0), tension=0.1))
veined = wingopt.solve(scene.replace(veins=veins), tolerance=1e-6)
print(veined.success, veined.status.name, f"chord {veined.chord:.4f} L")
vref = shoot_veins(scene.replace(veins=veins))
xv, yv, _ = vref.sample(veined.s)
vein_gap = float(np.max(np.hypot(xv - veined.x, yv - veined.y)))
print(f"largest distance to the vein shooting reference: {vein_gap:.1e} L")

fig, ax = plt.subplots(figsize=(7.5, 3.4))
ax.plot(xf, yf, color="0.6", lw=1.5, label="no vein")
xvf, yvf, _ = vref.sample(np.linspace(0, 1, 400))
ax.plot(xvf, yvf, "tab:red", lw=1.5, label="two veins, tension 0.1 F each (shooting)")
ax.plot(veined.x, veined.y, "o", color="tab:red", ms=3, label=f"wingopt.solve ({veined.segments} segments)")
for v in veins:
    j = int(np.argmin(np.abs(veined.s - v.s)))
    ax.plot([veined.x[j], v.anchor[0]], [veined.y[j], v.anchor[1]], "k-", lw=0.8)
    ax.plot(*v.anchor, "ks", ms=4)
ax.plot([], [], "k-s", lw=0.8, ms=4, label="vein: junction to anchor")
ax.set(xlabel="x / L", ylabel="y / L", title="veins pull the margin towards their anchors")
ax.set_aspect("equal")
ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5), frameon=False)
fig.tight_layout()

# %% [markdown]
# ## Checks
#
# These assertions make the notebook fail in CI if the science breaks: the solver agrees with
# both independent integrators, the moving bump gives stable wings, the list of equilibria has
# exactly one stable wing for `two_bump(3)` at F = 1, and the diagram finds the same wings.

# %%
assert wing.success and wing.branch == "wing" and wing.stable
assert shooting_gap < 1e-5, shooting_gap
assert all(sh.success for sh in bump_wings)
assert sum(e.stable for e in wings_found) == 1 and len(wings_found) >= 2
assert diag.success, diag.message
assert len(wing_angles) >= len(listed)
assert all(min(abs(a - b) for a in wing_angles) < 1.0 for b in listed), (wing_angles, listed)
assert veined.success and vref.success and vein_gap < 1e-4, vein_gap
