# %% [markdown]
# # Real wings from ../shared/wings
# Drosophila (Morphbank images by David Houle via github.com/agporto/ml-morph,
# CC BY-NC-SA 3.0 US) and mosquito wings (github.com/KNolte19/MosquitoWingClassifier,
# CC BY 4.0).  Skips when the folder is absent.  For each image: automatic hinge
# (narrowest section near the base), output least squares, rebuild error and the
# tension interval.

# %%
import glob
import os
import numpy as np
import matplotlib.pyplot as plt
from wingopt.inverse.contour import IMAGE_MIN_WIDTH, load_margin
from wingopt.inverse.methods import infer_stiffness, pressure_interval

SMALL = os.environ.get("WINGOPT_SMALL") == "1"
here = os.path.dirname(os.path.abspath(__file__)) if "__file__" in globals() else os.getcwd()
WINGS = os.environ.get("WINGOPT_WINGS", os.path.join(here, "..", "..", "shared", "wings"))
files = sorted(glob.glob(os.path.join(WINGS, "*.jpg")) + glob.glob(os.path.join(WINGS, "*.png")))
if SMALL:
    files = [f for f in files if "cx_pipiens" in f]
if not files:
    print(f"no wing images in {WINGS}; skipping")

# %%
rows = []
for f in files:
    pts, info = load_margin(f)
    est = infer_stiffness(pts, method="output", min_width=IMAGE_MIN_WIDTH)
    lo, hi = pressure_interval(est.geometry)
    rows.append((os.path.basename(f), est.rebuild_error, lo, hi))
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.2))
    ax[0].imshow(info["image"], cmap="gray")
    ax[0].plot(pts[:, 0], pts[:, 1], "r-", lw=2, alpha=0.6)
    ax[0].plot(est.rebuilt[:, 0], est.rebuilt[:, 1], "b-", lw=1)
    ax[0].set_title(f"{os.path.basename(f)}: rebuild {100 * est.rebuild_error:.2f}% L", fontsize=8)
    ax[1].semilogy(est.s, est.kappa)
    ax[1].set_xlabel("s")
    ax[1].set_ylabel("kappa / (F L^2)")
    fig.tight_layout()
for r in rows:
    print("%-42s rebuild %.2f%% L, total pressure in [%.3g, %.3g]" % (r[0], 100 * r[1], r[2], r[3]))

# %%
for name, err, lo, hi in rows:
    assert err < 0.05 or "raw" in name, name
    assert lo <= 0 <= hi
