# %% [markdown]
# # Real wings from ../shared/wings
# Drosophila (Morphbank images by David Houle via github.com/agporto/ml-morph,
# CC BY-NC-SA 3.0 US) and mosquito wings (github.com/KNolte19/MosquitoWingClassifier,
# CC BY 4.0).  Skips when the folder is absent.  For each image: automatic hinge
# (narrowest section near the base), the default shape-space fit, its own check
# (success, status, rebuild error) and the tension interval.

# %%
import glob
import os

import matplotlib.pyplot as plt

from wingopt.inverse import infer_stiffness, pressure_interval
from wingopt.inverse.margin import load_margin
from wingopt.inverse.smoothing import IMAGE_MIN_WIDTH

SMALL = os.environ.get("WINGOPT_SMALL") == "1"
here = os.path.dirname(os.path.abspath(__file__)) if "__file__" in globals() else os.getcwd()
WINGS = os.environ.get("WINGOPT_WINGS", os.path.join(here, "..", "..", "shared", "wings"))
files = sorted(glob.glob(os.path.join(WINGS, "*.jpg")) + glob.glob(os.path.join(WINGS, "*.png")))
if SMALL:
    files = [f for f in files if "cx_pipiens" in f or "63014" in f]
if not files:
    print(f"no wing images in {WINGS}; skipping")
# The test runner sets WINGOPT_REQUIRE_WINGS=1 only where it found the folder: then an
# empty list is an error, not a vacuous pass.
if os.environ.get("WINGOPT_REQUIRE_WINGS") == "1" and not files:
    raise FileNotFoundError(f"no wing images in {WINGS}")

# %%
rows = []
for f in files:
    pts, info = load_margin(f)
    est = infer_stiffness(pts, min_width=IMAGE_MIN_WIDTH)
    lo, hi = pressure_interval(est.geometry)
    rows.append((os.path.basename(f), est.success, est.status.name, est.rebuild_error, lo, hi))
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.2))
    ax[0].imshow(info["image"], cmap="gray")
    ax[0].plot(pts[:, 0], pts[:, 1], "r-", lw=2, alpha=0.6)
    ax[0].plot(est.rebuilt[:, 0], est.rebuilt[:, 1], "b-", lw=1)
    ax[0].set_title(f"{os.path.basename(f)}: {est.status.name}, rebuild {100 * est.rebuild_error:.2f}% L",
                    fontsize=8)
    ax[1].semilogy(est.s, est.kappa)
    ax[1].set_xlabel("s")
    ax[1].set_ylabel("kappa / (F L^2)")
    fig.tight_layout()
for r in rows:
    print(f"{r[0]:42s} {r[1]!s:5s} {r[2]:14s} rebuild {100 * r[3]:.2f}% L, total pressure in [{r[4]:.3g}, {r[5]:.3g}]")

# %%
# Honesty: success exactly when the rebuild is within the allowed 2 % of L.
for name, ok, status, err, lo, hi in rows:
    assert ok == (err <= 0.02), (name, status, err)
    assert lo <= 0 <= hi
