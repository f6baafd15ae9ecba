# %% [markdown]
# # Recovering a known stiffness from synthetic margins with noise
# Shapes come from an independent shooting integrator (`synthetic_margin`); noise
# sigma (in margin lengths) is added to both coordinates; every method is run.

# %%
import os

import matplotlib.pyplot as plt
import numpy as np

from wingopt import profiles
from wingopt.inverse import infer_stiffness, synthetic_margin

SMALL = os.environ.get("WINGOPT_SMALL") == "1"
kf = profiles.asymmetric_bump()
xy, phi0 = synthetic_margin(kf, points=600 if SMALL else 1000)
sigmas = [0.0, 1e-4] if SMALL else [0.0, 1e-4, 1e-3]
methods = ["closed", "lsq"] if SMALL else ["paper", "closed", "lsq", "output"]

# %%
errors = {}
fig, axs = plt.subplots(1, len(sigmas), figsize=(4 * len(sigmas), 3.2), squeeze=False)
for ax, sig in zip(axs[0], sigmas):
    pts = xy + sig * np.random.default_rng(0).standard_normal(xy.shape)
    ax.plot(np.linspace(0, 1, 201), kf(np.linspace(0, 1, 201)), "k-", lw=2, label="true")
    for m in methods:
        est = infer_stiffness(pts, method=m, smoothing="noise" if sig >= 1e-3 else "gcv",
                              rebuild=False)
        sel = (est.s >= 0.1) & (est.s <= 0.9)
        errors[(sig, m)] = float(np.max(np.abs(est.kappa - kf(est.s))[sel]) / kf(est.s)[sel].max())
        ax.plot(est.s, est.kappa, label=f"{m} ({100 * errors[(sig, m)]:.1f}%)")
    ax.set_ylim(0, 0.2)
    ax.set_title(f"sigma = {sig:g} L")
    ax.set_xlabel("s")
    ax.legend(fontsize=7)
fig.tight_layout()
print(errors)

# %%
assert errors[(0.0, "closed")] < 0.01 and errors[(0.0, "lsq")] < 0.02
assert errors[(1e-4, "lsq")] < 0.08
