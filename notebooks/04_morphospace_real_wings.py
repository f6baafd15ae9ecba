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
# # From wing images to a stiffness morphospace
#
# A comparative question: do the margins of different insects carry different stiffness
# profiles? This notebook runs the whole pipeline on a set of wing images:
#
# 1. `wingopt.batch.infer_many`: for each image, segmentation, the hinge cut, the default shape
#    fit of kappa(s) and its own check (the margin rebuilt from kappa must lie within 2 % of L of
#    the outline), all resampled on one common grid of s;
# 2. `wingopt.morphospace`: the group means and a principal component analysis (PCA) of
#    log kappa over the wings that passed their check;
# 3. the generator: a point of the morphospace back to a kappa profile and, through the forward
#    solver, to the margin it makes. That is what makes a PC axis readable as a shape change.
#
# Wings: the two CC BY 4.0 mosquito wings shipped in `tests/data/wings` (K. Nolte et al.,
# MosquitoWingClassifier) always; the *Drosophila* photographs of the shared wing folder
# (ml-morph, CC BY-NC-SA 3.0 US, `problems.wings_dir()`) when present.
#
# What it does and does not say: kappa is relative (units of F L^2, one force per wing), so
# the PCA compares the *distribution* of stiffness along the margin, not absolute stiffness.
# A point estimate of kappa carries features the outline does not determine (notebook 2, the
# envelope): differences near the hinges are not evidence. And a handful of wings is an
# illustration of the method, not a comparative result.

# %%
import os
import warnings
from pathlib import Path

warnings.filterwarnings("ignore", message="IProgress not found")   # tqdm without ipywidgets
import matplotlib.pyplot as plt
import numpy as np

import wingopt
from problems import wings_dir
from wingopt.batch import infer_many

SMALL = os.environ.get("WINGOPT_SMALL") == "1"      # CI runs fewer wings
plt.rcParams.update({"figure.dpi": 90, "font.size": 9, "axes.titlesize": 9})


def shipped_wings() -> Path:
    """tests/data/wings of this checkout (the notebook runs from notebooks/)."""
    for base in (Path.cwd(), *Path.cwd().parents):
        if (base / "tests" / "data" / "wings").is_dir():
            return base / "tests" / "data" / "wings"
    raise FileNotFoundError("tests/data/wings not found above the working directory")


def group_of(file: str) -> str:
    return Path(file).name.split("_")[0]            # "mosquito" or "drosophila"


files = sorted(str(p) for p in shipped_wings().glob("*.png"))
shared = wings_dir()
if shared.is_dir():
    fly = sorted(shared.glob("drosophila_mlmorph_*.jpg"))
    files += [str(p) for p in (fly[:4] if SMALL else fly)]
    print(f"shared wing folder found (wings_dir()): {len(fly)} Drosophila photographs")
else:
    print(f"no shared wing images at {shared}: the two shipped mosquito wings only")
print(f"{len(files)} images:", ", ".join(Path(f).name for f in files))

# %% [markdown]
# ## 1. The batch
#
# One row per image, each with its own `success`, `status` and `message`. `rebuild_error` is
# the largest distance between the outline and the margin rebuilt from the inferred kappa
# (units of L). `pressure_lo` and `pressure_hi` are the total pressures for which a kappa >= 0
# fits (notebook 3). Without `out=` nothing is written to disk; with it the batch writes the
# tables, a QC figure per wing and an overview, and can resume.

# %%
batch = infer_many(files, progress=False, qc=False)
print(batch.message, f"({batch.wall_time:.0f} s)")
table = batch.wings[["file", "success", "status", "rebuild_error", "pressure_lo", "pressure_hi",
                     "kappa_min", "kappa_max"]].copy()
table["file"] = [Path(f).name for f in table["file"]]
table.round(4)

# %% [markdown]
# ## 2. The morphospace
#
# `wingopt.morphospace` takes the wings that passed their check, floors kappa at 1e-4 and works
# on log kappa: stiffness is positive and varies over decades along a margin, so a PC score
# multiplies kappa by a factor rather than adding to it.

# %%
ms = wingopt.morphospace(batch, groups=group_of)
print(f"{ms.n} wings in {len(set(ms.groups))} groups; variance explained by the first axes:",
      ", ".join(f"PC {i + 1} {100 * e:.0f} %" for i, e in enumerate(ms.explained[:4])))
summary = ms.group_summary()
colours = {"drosophila": "tab:blue", "mosquito": "tab:red"}

fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
for g, row in summary.items():
    c = colours.get(g, "k")
    ax[0].fill_between(ms.s, row["lo"], row["hi"], color=c, alpha=0.2, lw=0)
    ax[0].plot(ms.s, row["mean"], color=c, lw=2, label=f"{g} (n = {row['n']}): geometric mean, 10-90 %")
ax[0].set_yscale("log")
ax[0].set(xlabel="s / L (from the anterior hinge)", ylabel="kappa / (F L^2)", title="kappa along the margin")
ax[0].legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), frameon=False)
for g in dict.fromkeys(ms.groups):
    sel = [i for i, q in enumerate(ms.groups) if q == g]
    ax[1].plot(ms.scores[sel, 0], ms.scores[sel, 1] if ms.scores.shape[1] > 1 else np.zeros(len(sel)),
               "o", color=colours.get(g, "k"), label=g)
ax[1].axhline(0, color="0.8", lw=0.6)
ax[1].axvline(0, color="0.8", lw=0.6)
ax[1].set(xlabel=f"PC 1 ({100 * ms.explained[0]:.0f} %)",
          ylabel=f"PC 2 ({100 * ms.explained[1]:.0f} %)" if ms.explained.size > 1 else "PC 2",
          title="PCA of log kappa")
ax[1].legend(fontsize=8)
fig.tight_layout()

# %% [markdown]
# ## 3. What an axis does to the wing
#
# `ms.pc_series(k, steps)` moves along axis k by a number of standard deviations of the
# scores, with every other score at 0, and solves the margin of that kappa with
# `wingopt.solve` (F = 1, pinned hinges, the stable wing). Here -1, 0 and +1 SD along PC 1.

# %%
steps = (-1.0, 0.0, 1.0)
series = ms.pc_series(0, steps)
fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
for (t, kappa, shape), col in zip(series, ("tab:purple", "k", "tab:green")):
    ax[0].plot(ms.s, kappa, color=col, label=f"{t:+.0f} SD")
    ax[1].plot(shape.x, shape.y, color=col,
               label=f"{t:+.0f} SD: chord {shape.chord:.2f} L, {shape.status.name}")
ax[0].set_yscale("log")
ax[0].set(xlabel="s / L", ylabel="kappa / (F L^2)", title="kappa along PC 1")
ax[0].legend(fontsize=8)
ax[1].set(xlabel="x / L", ylabel="y / L", title="the margins these kappa make (F = 1)")
ax[1].set_aspect("equal")
ax[1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5), frameon=False)
fig.tight_layout()

# %% [markdown]
# Reading it with care: PC 1 moves kappa most near the posterior hinge (s > 0.85), where the
# bending moment vanishes and the outline barely determines kappa (the envelope of notebooks 2
# and 3 is wide and unidentified there). So this axis is in good part a property of the fit's
# regularisation near the hinge, not of the wings. The middle of the margin, where kappa is
# identified, varies less. To compare wings only where their outlines determine kappa, run the
# batch with `band="envelope"` (about 10 s per wing) and use
# `wingopt.studies.morphospace.envelope_morphospace`, which keeps only the stretches identified
# on every wing, and `resample_pcs`, which says which axes survive the envelope's uncertainty.
#
# ## Checks
#
# The notebook fails in CI if: a shipped wing fails its check; the batch's kappa differs from a
# direct `wingopt.infer_stiffness` call on the same image (the batch adds no physics of its
# own); the PCA does not reconstruct every wing's log kappa from its scores; or the generator
# does not give a stable wing at the mean.

# %%
ok = {Path(f).name: bool(s) for f, s in zip(batch.wings["file"], batch.wings["success"])}
assert all(ok[Path(f).name] for f in files if "tests" in Path(f).parts), ok
assert ms.n >= 2 and abs(ms.explained.sum() - 1) < 1e-9
one = files[0]
direct = wingopt.infer_stiffness(one)
rows = batch.kappa[batch.kappa["file"] == batch.wings["file"].iloc[0]].sort_values("s")
k_direct = np.interp(rows["s"].to_numpy(), direct.s, direct.kappa)
assert np.allclose(rows["kappa"].to_numpy(), k_direct, rtol=1e-6), np.max(np.abs(rows["kappa"] - k_direct))
rebuilt = ms.log_mean + ms.scores @ ms.components
assert np.allclose(rebuilt, np.log(ms.kappa), atol=1e-8)
mean_shape = series[1][2]
assert mean_shape.success and mean_shape.branch == "wing", mean_shape.message
