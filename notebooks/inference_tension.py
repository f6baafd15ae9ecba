# %% [markdown]
# # Tension bound: for which total pressure p|r(L)|/F does a kappa >= 0 fit exist?
# Sign convention: p > 0 pushes the margin outward (increases the blade area);
# p < 0 is tension.  The exact closed-form interval is compared with the
# violation-depth interval and with a sweep of the constrained least squares.

# %%
import os

import matplotlib.pyplot as plt
import numpy as np

import wingopt
from wingopt import profiles
from wingopt.inverse import synthetic_margin, tension_study

SMALL = os.environ.get("WINGOPT_SMALL") == "1"
xy, _ = synthetic_margin(profiles.asymmetric_bump(), points=600)
totals = np.linspace(-0.4, 1.6, 21 if SMALL else 81)
study = tension_study(xy, totals, lsq=not SMALL)
strict = wingopt.pressure_interval(xy, violation_tolerance="strict")
auto = wingopt.pressure_interval(xy)
print("closed form (strict):", strict, " depth rule:", auto, " lsq sweep:", study.lsq_interval)

# %%
fig, ax = plt.subplots(1, 2, figsize=(9, 3.2))
ax[0].plot(study.totals, study.min_kappa, "o-")
ax[0].axhline(0, color="k", lw=0.5)
ax[0].axvline(strict[1], color="r", ls="--", label="closed-form bound")
ax[0].set_xlabel("total pressure p|r(L)|/F")
ax[0].set_ylabel("min kappa on [0.05, 0.95]")
ax[0].legend(fontsize=8)
ax[1].plot(study.totals, study.violation, "o-")
ax[1].set_xlabel("total pressure p|r(L)|/F")
ax[1].set_ylabel("violation depth / L")
fig.tight_layout()

# %%
assert strict[0] == -np.inf and abs(auto[1] - strict[1]) < 2e-3
assert np.all(study.min_kappa[study.totals < strict[1] - 1e-3] >= 0)
assert np.all(study.min_kappa[study.totals > strict[1] + 1e-3] < 0)
