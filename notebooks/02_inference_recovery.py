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
# # Recovering a known stiffness from noisy synthetic margins
#
# The inverse problem: given only the outline of a margin, what was its bending stiffness
# kappa(s)? To know whether an answer is right we need margins whose kappa we know. So
# here the margin is *made* from a chosen kappa by an independent integrator
# (`wingopt.studies.synthetic_margin`: scipy `solve_ivp` shooting, sharing no code with the
# inference), then measured with noise, and the inference is asked to recover kappa.
#
# Three questions:
#
# 1. **Noise and method.** How close does each method get at contour noise sigma = 0,
#    1e-4 L and 1e-3 L (for a 1000-pixel margin, 0.1 and 1 pixel)? Methods: `"closed"`
#    (kappa = moment / curvature, point by point), `"lsq"` (kappa >= 0 least squares on the
#    moment balance), `"shape"` (the default: fit the *shape* among the margins the model
#    can make), and in the full run also `"paper"` (the paper's difference scheme) and
#    `"output"` (kappa fitted through the forward solver).
# 2. **Speed against accuracy** of the default method: its resolution, the number of
#    segments N of `ShapeSpace(segments=N)`, against run time and error.
# 3. **What the outline determines.** `band="envelope"` bounds, over *every* kappa whose
#    margin fits the data, the local harmonic mean of kappa over stretches of length l.
#    We check that the truth lies inside.
#
# Units: L = 1 and F = 1, so kappa means kappa / (F L^2); only kappa's shape along the
# margin, not its absolute value, can come from an outline without a force measurement.
# What this does not show: real outlines also carry segmentation errors and shapes the
# model cannot make (see the real-wing notebooks).

# %%
import os
import time
import warnings

warnings.filterwarnings("ignore", message="IProgress not found")   # tqdm without ipywidgets
import matplotlib.pyplot as plt
import numpy as np

from wingopt import profiles
from wingopt.inverse import ShapeSpace, infer_stiffness
from wingopt.inverse.envelope import harmonic_mean
from wingopt.plotting.envelope import draw_envelope
from wingopt.studies import synthetic_margin
from wingopt.studies.synthetic import observed

SMALL = os.environ.get("WINGOPT_SMALL") == "1"      # CI runs fewer methods and resolutions
plt.rcParams.update({"figure.dpi": 90, "font.size": 9, "axes.titlesize": 9})

truth = profiles.asymmetric_bump()
xy, phi0 = synthetic_margin(truth, points=600 if SMALL else 1000)
s_fine = np.linspace(0, 1, 2001)
print(f"synthetic margin: {len(xy)} points, hinge angle phi(0) = {np.degrees(phi0):.1f} deg, "
      f"chord {xy[-1, 0]:.3f} L")


def kappa_error(est):
    """Largest |kappa - truth| on s in [0.1, 0.9], relative to the largest true kappa there."""
    sel = (est.s >= 0.1) & (est.s <= 0.9)
    k_true = truth(est.s[sel])
    return float(np.max(np.abs(est.kappa[sel] - k_true)) / k_true.max())


# %% [markdown]
# ## 1. Noise and method
#
# Every estimate checks itself: its kappa is solved forward again and the rebuilt margin must
# lie within 2 % of L of the data (`success`, `status`, `rebuild_error`). The error column is
# the largest error of kappa on s in [0.1, 0.9] (the hinge ends, where the bending moment
# vanishes, say little about kappa), relative to the largest true kappa.

# %%
sigmas = [0.0, 1e-4, 1e-3]
methods = ["closed", "lsq", "shape"] if SMALL else ["paper", "closed", "lsq", "output", "shape"]
rng = np.random.default_rng(1)
noisy = {sig: xy + sig * rng.standard_normal(xy.shape) for sig in sigmas}
results = {}
print(f"{'sigma/L':>8s} {'method':>7s} {'success':>7s} {'status':>18s} {'rebuild/L':>9s} "
      f"{'kappa err':>9s} {'time s':>6s}")
for sig in sigmas:
    for m in methods:
        if m == "paper" and sig > 0:
            continue        # the paper's scheme differentiates the data twice: no noise
        t0 = time.perf_counter()
        est = infer_stiffness(noisy[sig], method=m, smoothing="noise" if sig >= 1e-3 else "gcv")
        dt = time.perf_counter() - t0
        results[(sig, m)] = (est, kappa_error(est), dt)
        print(f"{sig:8.0e} {m:>7s} {est.success!s:>7s} {est.status.name:>18s} "
              f"{est.rebuild_error:9.4f} {kappa_error(est):9.3f} {dt:6.2f}")

# %%
fig, axs = plt.subplots(1, len(sigmas), figsize=(11, 3.3), sharey=True)
for ax, sig in zip(axs, sigmas):
    ax.plot(s_fine, truth(s_fine), "k-", lw=2.5, alpha=0.35, label="truth")
    for m in methods:
        if (sig, m) in results:
            est, err, _ = results[(sig, m)]
            ax.plot(est.s, est.kappa, lw=1.1, ls="-" if est.success else ":",
                    label=f"{m}: {100 * err:.0f} %{'' if est.success else ' (fails check)'}")
    ax.set_ylim(0, 0.2)
    ax.set(title=f"noise sigma = {sig:g} L", xlabel="s / L")
    ax.legend(fontsize=7, loc="upper right")
axs[0].set_ylabel("kappa / (F L^2)")
fig.tight_layout()

# %% [markdown]
# Reading the table and figure: without noise every method recovers kappa to about 1 %.
# With noise the point-by-point methods (`closed`, `lsq`) amplify it: they divide by the
# curvature, which noise perturbs most. At sigma = 1e-3 L they no longer rebuild the
# margin within 2 % of L and say so (`REBUILD_MISS`). The shape fit stays a margin the
# model can make, so it rebuilds; its kappa is then smoother than the truth, and the error
# figure says how much detail the noise erased. A method that fails its check has told you
# not to use its kappa.
#
# ## 2. Speed against accuracy: the resolution N of the shape fit
#
# The shape fit works on a curve of N segments. More segments resolve kappa finer but cost
# time. Three noise replicates at sigma = 1e-4 L (two in CI), times measured in this run on
# this machine (they move with the machine's load).

# %%
Ns = [40, 80, 120] if SMALL else [30, 40, 60, 80, 120, 160, 200]
replicates = 2 if SMALL else 3
trade = {N: [] for N in Ns}
for r in range(replicates):
    pts = xy + 1e-4 * np.random.default_rng(10 + r).standard_normal(xy.shape)
    for N in Ns:
        t0 = time.perf_counter()
        est = infer_stiffness(pts, method=ShapeSpace(segments=N))
        trade[N].append((time.perf_counter() - t0, kappa_error(est), est.rebuild_error, est.success))
print(f"{'N':>4s} {'median time s':>13s} {'median kappa err':>16s} {'worst rebuild/L':>15s} {'all succeed':>11s}")
for N in Ns:
    t, e, rb, ok = np.array(trade[N], dtype=float).T
    print(f"{N:4d} {np.median(t):13.2f} {np.median(e):16.3f} {rb.max():15.4f} {bool(ok.all())!s:>11s}")

# %%
fig, ax = plt.subplots(1, 2, figsize=(9.5, 3.3))
for N in Ns:
    t, e, rb, _ = np.array(trade[N], dtype=float).T
    ax[0].plot(np.median(t), np.median(e), "o", color="tab:blue")
    ax[0].set_ylim(0, None)
    ax[0].annotate(f"N = {N}", (np.median(t), np.median(e)), textcoords="offset points", xytext=(5, 4),
                   fontsize=8)
    ax[1].plot([N] * len(rb), rb, "o", color="tab:orange", alpha=0.7)
ax[0].set(xlabel="fit time per margin, s (median)", ylabel="kappa error on [0.1, 0.9] (median)",
          title="speed against accuracy")
ax[0].yaxis.set_major_formatter(plt.matplotlib.ticker.PercentFormatter(1.0))
ax[1].axhline(0.02, color="r", ls="--", lw=1, label="rebuild limit 2 % L")
ax[1].set(xlabel="segments N", ylabel="rebuild distance / L", title="every fit rebuilds its margin",
          yscale="log")
ax[1].legend(fontsize=8)
fig.tight_layout()

# %% [markdown]
# The error falls quickly up to N of about 60-80 and then levels off: past that the noise, not
# the resolution, limits what can be recovered, while the time keeps growing with N. The
# default N = 120 keeps a margin above the coarsest resolutions that still pass.
#
# ## 3. What the outline determines: the envelope
#
# A single best-fit kappa hides how many other profiles would fit the same outline just as
# well. Pointwise bounds on kappa are useless (straightening one tiny segment costs almost
# no misfit and sends kappa there to infinity). What an outline does fix is how much the
# margin turns over a stretch against the moment it carries there, that is the stretch's
# **local harmonic mean**
#
# $$K_l(s) = \frac{l}{\int_{s-l/2}^{s+l/2} ds' / \kappa(s')} .$$
#
# `infer_stiffness(points, band="envelope")` bounds K_l from below and above over every
# profile that fits the outline within the model misfit, follows it everywhere and is no
# rougher than a stated budget (`wingopt.inverse.envelope`). `est.identified` marks where
# the envelope is narrower than one decade and off the fit's cap and floor: where the data,
# not the smoothing prior, determine kappa.
#
# The margin below is "measured": noise 3e-4 L, a random rotation and a scale in pixels
# (`wingopt.studies.synthetic.observed`). The truth's K_l is computed independently of any
# fit by `wingopt.inverse.envelope.harmonic_mean`.

# %%
ob = observed(xy, np.random.default_rng(3), noise=3e-4, reverse=False)
lengths = [0.1] if SMALL else [0.2, 0.1, 0.05]
envelopes = {}
for l in lengths:
    t0 = time.perf_counter()
    est_env = infer_stiffness(ob.points, band="envelope", resolution_length=l)
    env = est_env.envelope
    K_true = harmonic_mean(s_fine, truth(s_fine), env.s, env.length)
    inside = (K_true >= env.lower * (1 - 1e-6)) & (K_true <= env.upper * (1 + 1e-6))
    envelopes[l] = (est_env, env, K_true, inside)
    print(f"l = {l:4.2f} L: {est_env.status.name}, envelope {env.status.name}, {env.s.size} stretches, "
          f"identified {env.identified.sum()}, truth inside {inside.sum()}/{inside.size}, "
          f"median width {np.median(env.width):.2f} decade, {time.perf_counter() - t0:.1f} s")

# %%
est_env, env, K_true, inside = envelopes[0.1]
half = env.length / 2
fig, ax = plt.subplots(figsize=(9, 4))
draw_envelope(ax, env)
ax.plot(s_fine, truth(s_fine), color="0.5", lw=1, label="true kappa(s)")
ax.step(np.r_[env.s - half, 1.0], np.r_[K_true, K_true[-1]], where="post", color="tab:red", lw=1.5,
        label="true K_l (harmonic mean over each stretch)")
ax.plot(est_env.s, est_env.kappa, color="tab:blue", lw=1, alpha=0.8, label="estimate kappa(s)")
ax.set_yscale("log")
ax.set(xlabel="s / L", ylabel="kappa / (F L^2)",
       title=f"envelope at l = {env.length:g} L: the truth's K_l lies inside on "
             f"{inside.sum()} of {inside.size} stretches")
ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, frameon=False)
fig.tight_layout()

# %%
if len(lengths) > 1:
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for l in lengths:
        _, e, _, _ = envelopes[l]
        ax.plot(e.s, e.width, "o-", label=f"l = {l:g} L")
    ax.axhline(1.0, color="k", ls=":", lw=1, label="identified below 1 decade")
    ax.set(xlabel="stretch centre s / L", ylabel="envelope width (decades)",
           title="shorter stretches: wider bounds", yscale="log")
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5), frameon=False)
    fig.tight_layout()

# %% [markdown]
# The envelope is narrow in the middle of the margin, where the moment is large and the outline
# pins down kappa, and wide at the hinges, where the moment vanishes. Asking for a finer
# resolution (shorter l) widens the bounds: an outline does not determine kappa's fine detail.
# A kappa feature narrower than l, or in an unidentified stretch, is a property of the
# regularisation, not of the wing.
#
# ## Checks
#
# The notebook fails in CI if any of these breaks: the methods recover the noise-free kappa,
# the shape fit succeeds at every noise level and resolution, its error at sigma = 1e-4 L is
# small, the point-by-point methods admit failure at 1e-3 L rather than claim success, and the
# truth's harmonic mean lies inside every envelope on every stretch in [0.1, 0.9].

# %%
assert results[(0.0, "closed")][1] < 0.02 and results[(0.0, "lsq")][1] < 0.03
assert all(results[(sig, "shape")][0].success for sig in sigmas)
assert results[(1e-4, "shape")][1] < 0.05, results[(1e-4, "shape")][1]
for m in ("closed", "lsq"):
    est, err, _ = results[(1e-3, m)]
    assert est.success == (est.rebuild_error <= 0.02), (m, est.status, est.rebuild_error)
for N in Ns:
    assert all(ok for *_, ok in trade[N]), N
    assert max(rb for _, _, rb, _ in trade[N]) <= 0.02
for l, (est_l, env_l, _, inside_l) in envelopes.items():
    assert est_l.success and est_l.band_kind == "envelope", est_l.message
    core = (env_l.s >= 0.1) & (env_l.s <= 0.9)
    assert inside_l[core].all(), (l, env_l.s[core][~inside_l[core]])
    assert env_l.identified[core].mean() >= 0.5, l
