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
# # The tension bound on real wings
#
# The blade between the veins can pull on the margin (tension) or push it outward
# (pressure). The paper asks: **how much blade tension is compatible with a measured
# margin**, if the margin's stiffness must stay positive? With the chord along x and the
# margin above it, the moment balance of the margin is
#
# $$\kappa(s)\,\phi'(s) = N(s) = -y(s) + \frac{P}{d}\, Q(s), \qquad Q = \tfrac12\left(|r - c|^2 - |c|^2\right),$$
#
# with P = p d / F the total pressure (the paper's p |r(L)|, in units of the pinching force F;
# P > 0 pushes outward, P < 0 is tension), d the chord and c its midpoint. At fixed shape N is
# affine in P, and kappa = N / phi' >= 0 holds at a point exactly when N phi' >= 0. So each
# point of the margin allows a half-line of P, and their intersection is the **pressure
# interval** of the margin (`wingopt.inverse.pressure_interval`).
#
# This notebook computes, on real outlines:
#
# 1. the interval on the raw outline (by the depth of the stretches that would need kappa < 0)
#    and on the model's fit of it (exactly, by the closed form), checked against a brute-force
#    sweep;
# 2. the sweep itself (`tension_study`): the depth of the violation and the smallest kappa as
#    P changes;
# 3. the **tension threshold** over every stiffness profile the outline allows
#    (`tension_threshold_range` on the envelope of notebook 2): the P at which the first point
#    of the margin would need kappa < 0.
#
# Wings: the two CC BY 4.0 mosquito wings shipped in `tests/data/wings` (K. Nolte et al.,
# MosquitoWingClassifier), always; the *Drosophila* photographs of the shared wing folder
# (`problems.wings_dir()`, ml-morph, CC BY-NC-SA 3.0 US) when it is present,
# with the hinge cut along the TPS landmarks 6 and 12. What this does not do: it does not
# measure a pressure; it says which pressures the shape alone excludes under this model.

# %%
import os
import warnings
from pathlib import Path

warnings.filterwarnings("ignore", message="IProgress not found")   # tqdm without ipywidgets
import matplotlib.pyplot as plt
import numpy as np

from problems import wings_dir
from wingopt.imaging.margin import load_margin
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH, smooth_margin
from wingopt.inverse import infer_stiffness, pressure_interval, tension_study
from wingopt.inverse.pressure import tension_threshold_range
from wingopt.io.tps import LandmarkHinge
from wingopt.plotting.envelope import draw_envelope

SMALL = os.environ.get("WINGOPT_SMALL") == "1"      # CI runs fewer wings
plt.rcParams.update({"figure.dpi": 90, "font.size": 9, "axes.titlesize": 9})


def shipped_wings() -> Path:
    """tests/data/wings of this checkout (the notebook runs from notebooks/)."""
    for base in (Path.cwd(), *Path.cwd().parents):
        if (base / "tests" / "data" / "wings").is_dir():
            return base / "tests" / "data" / "wings"
    raise FileNotFoundError("tests/data/wings not found above the working directory")


SHIPPED, SHARED = shipped_wings(), wings_dir()
cases = [("Culex pipiens", SHIPPED / "mosquito_balrog_cx_pipiens_01.png", None)]
if not SMALL:
    cases.append(("Aedes aegypti", SHIPPED / "mosquito_balrog_ae_aegypti_01.png", None))
tps = SHARED / "drosophila_mlmorph_tps-example.tps"
if SHARED.is_dir() and tps.exists():
    for n in ([63014] if SMALL else [63014, 63001, 63050]):
        cases.append((f"Drosophila {n}", SHARED / f"drosophila_mlmorph_{n}.jpg", LandmarkHinge(str(tps))))
    print("shared wing folder found (problems.wings_dir()): the Drosophila too")
else:
    print(f"no shared wing images at {SHARED}: the shipped mosquito wings only")
print([name for name, *_ in cases])

# %% [markdown]
# ## The outlines and their fits
#
# Each image goes through segmentation, the hinge cut and the default shape fit with its
# envelope (`band="envelope"`); the fit is checked by rebuilding the margin from its kappa.
# Red: the measured margin; blue: the margin rebuilt from the inferred kappa.

# %%
wings = {}
for name, path, hinge in cases:
    pts, info = load_margin(path, hinge)
    est = infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH, band="envelope")
    fit = smooth_margin(est.info["fitted"], smoothing=0.02)       # the model's curve, L = 1
    wings[name] = dict(points=pts, info=info, est=est, fit=fit, env=est.envelope)
    print(f"{name:15s} {est.status.name}: rebuild {100 * est.rebuild_error:.2f} % L, hinge "
          f"{info.get('rule')}, {int(est.info['envelope'].identified.sum())} of "
          f"{est.info['envelope'].s.size} stretches identified")

cols = min(3, len(wings))
rows = -(-len(wings) // cols)
fig, axs = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.5 * rows + 0.4), squeeze=False)
for ax in axs.flat[len(wings):]:
    ax.set_axis_off()
for ax, (name, w) in zip(axs.flat, wings.items()):
    img = w["info"]["image"]
    k = max(1, img.shape[1] // 200)                  # a light figure: the image at about 200 px
    ax.imshow(img[::k, ::k], cmap="gray", extent=(0, img.shape[1], img.shape[0], 0))
    ax.plot(w["points"][:, 0], w["points"][:, 1], "r-", lw=2, alpha=0.6, label="margin from the image")
    ax.plot(w["est"].rebuilt[:, 0], w["est"].rebuilt[:, 1], "b-", lw=0.8,
            label="margin rebuilt from the inferred kappa")
    ax.set_title(f"{name}\n{w['est'].status.name}, rebuild {100 * w['est'].rebuild_error:.1f} % L")
    ax.set_axis_off()
handles, labels = axs.flat[0].get_legend_handles_labels()
fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=8, frameon=False)
fig.tight_layout(rect=(0, 0.07, 1, 1))                 # room for the legend under the panels

# %% [markdown]
# ## 1. The pressure interval, and a brute-force check
#
# Two curves per wing. The **outline** is noisy: it has small concave stretches (phi' y > 0)
# even at P = 0, where no kappa >= 0 fits, so the exact interval is empty; the default rule
# instead allows P as long as the stretches that would need kappa < 0 are no deeper than they
# are at P = 0 plus the noise. The **fit** is a margin the model can make, so its exact
# interval (`violation_tolerance="strict"`) exists. The brute-force check below evaluates
# sgn(phi') N(P) on a fine grid of P with its own Q and compares the feasible grid points with
# the interval.

# %%
def feasible(geom, P, window=(0.05, 0.95)):
    """Brute force: sgn(phi') N(P) >= -3 sigma on the window (Q computed here)."""
    d = geom.x[-1]
    Q = 0.5 * ((geom.x - d / 2) ** 2 + geom.y ** 2 - (d / 2) ** 2)
    sel = (geom.s >= window[0]) & (geom.s <= window[1]) & (geom.dphi != 0)
    N = -geom.y + (P / d) * Q
    return bool(np.all(np.sign(geom.dphi[sel]) * N[sel] >= -max(3 * geom.noise, 1e-6)))


grid = np.linspace(-12, 3, 1501)
print(f"{'wing':15s} {'outline (depth rule)':>22s} {'fit (exact)':>20s} {'brute force on the fit':>24s}")
for name, w in wings.items():
    w["outline_interval"] = pressure_interval(w["points"], min_width=IMAGE_MIN_WIDTH)
    w["fit_interval"] = pressure_interval(w["fit"], violation_tolerance="strict")
    ok = np.array([feasible(w["fit"], P) for P in grid])
    w["brute"] = (grid[ok].min(), grid[ok].max()) if ok.any() else (np.nan, np.nan)
    w["brute_ok"] = ok
    fmt = lambda iv: f"[{iv[0]:7.3f}, {iv[1]:6.3f}]"
    print(f"{name:15s} {fmt(w['outline_interval']):>22s} {fmt(w['fit_interval']):>20s} "
          f"{fmt(w['brute']):>24s}")

# %%
finite = [w[k][0] for w in wings.values() for k in ("outline_interval", "fit_interval") if np.isfinite(w[k][0])]
left = 1.15 * min(finite + [-10.0])                # every finite bound on the axis
fig, ax = plt.subplots(figsize=(8, 0.55 * len(wings) + 1.2))
for i, w in enumerate(wings.values()):
    for dy, key, col, lab in ((0.13, "outline_interval", "tab:grey", "outline, depth rule"),
                              (-0.13, "fit_interval", "tab:blue", "fit, exact")):
        lo, hi = w[key]
        a, b = max(lo, left), min(hi, 3)
        ax.plot([a, b], [i + dy, i + dy], color=col, lw=5, solid_capstyle="butt", label=lab if i == 0 else None)
        if lo == -np.inf:
            ax.annotate("", xy=(left - 0.3, i + dy), xytext=(left + 0.8, i + dy),
                        arrowprops=dict(arrowstyle="->", color=col))
        else:
            ax.text(lo - 0.3, i + dy, f"{lo:.1f}", ha="right", va="center", fontsize=7, color=col)
ax.axvline(0, color="k", lw=0.8)
ax.set_yticks(range(len(wings)), list(wings))
ax.set_xlim(left - 2.5, 3)
ax.set(xlabel="total pressure P = p d / F  (P < 0: tension; an arrow: no tension bound)",
       title="total pressures for which a kappa >= 0 fits each margin")
ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=2, frameon=False)
fig.tight_layout()

# %% [markdown]
# Every wing allows *outward* pressure only up to about P = 0.1-1 F: more would bulge the
# margin beyond what a kappa >= 0 can hold. Tension is much less constrained. On the mosquito
# margins it is not bounded at all: no point of them would need kappa < 0 however hard the
# blade pulls. On the *Drosophila* fits the exact bound on the window [0.05, 0.95] sits at
# 10-20 F of tension, a thousand times the paper's 0.01 F; on the outlines the depth rule
# finds no tension bound either.
#
# ## 2. The sweep: where does kappa >= 0 fail?
#
# `tension_study` sweeps P. On the outline (left) it records the depth of the stretches where
# kappa < 0 would be needed: flat under tension, rising steeply once outward pressure passes
# the bound. On the fit (right) it records the smallest closed-form kappa = N / phi' on the
# window: positive inside the exact interval, negative outside (a symmetric-log axis).

# %%
totals = np.linspace(-3, 2, 51 if SMALL else 101)
fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
for name, w in wings.items():
    st = tension_study(w["est"].geometry, totals, lsq=False)
    w["study"] = st
    ax[0].plot(st.totals, st.violation, label=name)
    ax[1].plot(totals, tension_study(w["fit"], totals, lsq=False).min_kappa, label=name)
ax[0].set(xlabel="total pressure P / F", ylabel="violation depth / L", yscale="log",
          title="outline: depth of the stretches needing kappa < 0")
ax[1].axhline(0, color="k", lw=0.6)
ax[1].set_yscale("symlog", linthresh=1e-3)
ax[1].set(xlabel="total pressure P / F", ylabel="min kappa on [0.05, 0.95]",
          title="fit: smallest closed-form kappa")
ax[1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5), frameon=False)
fig.tight_layout()

# %% [markdown]
# ## 3. The tension threshold over every profile that fits
#
# The threshold of one kappa profile is the P at which its first point turns negative. It
# depends on kappa near the hinges, which the outline does not determine well (notebook 2).
# `tension_threshold_range` takes the profiles at the envelope's lower and upper bounds and
# returns the range of thresholds over the envelope, on all stretches and on the identified
# ones only. NaN means that no point can turn negative under tension.

# %%
for name, w in wings.items():
    est, env = w["est"], w["env"]
    w["T_all"] = tension_threshold_range(w["fit"], env, est.s, est.kappa)
    w["T_id"] = tension_threshold_range(w["fit"], env, est.s, est.kappa, identified_only=True)
    T = w["T_all"]
    print(f"{name:15s} all stretches: T in [{T['T_upper']:.3g}, {T['T_lower']:.3g}] at s = "
          f"{T['s_lower']:.3g} (estimate {T['T_estimate']:.3g});  identified stretches only: "
          f"{w['T_id']['T_lower']:.3g}")

# %%
name = next((n for n in wings if n.startswith("Drosophila")), next(iter(wings)))
w = wings[name]
fig, ax = plt.subplots(figsize=(9, 3.6))
draw_envelope(ax, w["env"])
ax.plot(w["est"].s, w["est"].kappa, color="tab:blue", lw=1, label="estimate kappa(s)")
if np.isfinite(w["T_all"]["s_lower"]):
    ax.axvline(w["T_all"]["s_lower"], color="tab:red", ls="--", lw=1,
               label=f"where tension first turns kappa < 0 (T in [{w['T_all']['T_upper']:.2f}, "
                     f"{w['T_all']['T_lower']:.3f}] F)")
ax.set_yscale("log")
ax.set(xlabel="s / L (from the anterior hinge)", ylabel="kappa / (F L^2)", title=f"{name}: envelope and threshold")
ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.17), ncol=2, frameon=False)
fig.tight_layout()

# %% [markdown]
# Where a threshold exists, it sits at the anterior hinge, on a stretch the envelope does not
# identify: there the profiles that fit range from tension-proof (about 1 F) to the paper's
# order (0.003 F), so the outline does not fix the threshold. On the identified stretches no
# amount of tension turns kappa negative. The paper's small threshold is a property of the
# stiffness assumed at the hinge, not of the measured shape.
#
# ## Checks
#
# The notebook fails in CI if: a fit fails its rebuild check; the exact interval of a fit
# disagrees with the brute-force grid (every feasible grid point inside, every point inside
# feasible, the ends within a grid step); the outline's interval does not contain P = 0;
# or a threshold over the envelope is not confirmed by evaluating the bound profiles' kappa
# just before and just after it.

# %%
step = grid[1] - grid[0]
for name, w in wings.items():
    assert w["est"].success, (name, w["est"].message)
    lo, hi = w["fit_interval"]
    assert np.isfinite(hi) and hi > 0, (name, w["fit_interval"])
    inside = (grid >= lo) & (grid <= hi)
    assert np.array_equal(w["brute_ok"][inside], np.ones(inside.sum(), bool)), name
    assert not w["brute_ok"][~inside].any(), name
    assert abs(w["brute"][1] - hi) <= step, (name, w["brute"], hi)
    assert abs(w["brute"][0] - max(lo, grid[0])) <= step, (name, w["brute"], lo)
    assert w["outline_interval"][0] <= 0 <= w["outline_interval"][1], name
    T = w["T_all"]
    if np.isfinite(T["T_lower"]):
        assert T["T_upper"] <= T["T_estimate"] <= T["T_lower"] < 0, T
        fit, env, est = w["fit"], w["env"], w["est"]
        d = fit.x[-1]
        Q = 0.5 * ((fit.x - d / 2) ** 2 + fit.y ** 2 - (d / 2) ** 2)
        i = env.stretch_of(fit.s)
        k0 = np.interp(fit.s, est.s, est.kappa) * (env.lower / env.estimate)[i]   # the lower member
        inner = slice(1, -1)                                   # the pinned ends: Q = 0 = phi' / 0
        member = lambda P: k0[inner] + (P / d) * Q[inner] / fit.dphi[inner]
        assert member(0.99 * T["T_lower"]).min() >= 0 > member(1.01 * T["T_lower"]).min(), name
