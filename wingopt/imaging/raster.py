"""Raster operations of the segmentation: disk morphology, clean-up, block averaging and back.

- :func:`disk_morphology` -- erosion or dilation by a disk, row-decomposed;
- :func:`clean_mask` -- closing, hole filling, opening, largest component;
- :func:`block_mean` / :func:`upsample_mask` -- an image to its working size and a working
  mask back to full size.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi
from skimage import measure, morphology

__all__ = ["disk_morphology", "clean_mask", "block_mean", "upsample_mask"]


def disk_morphology(mask: np.ndarray, r: int, erode: bool) -> np.ndarray:
    """Binary erosion (or dilation) by ``skimage.morphology.disk(r)``, outside the image 0.

    Exactly ``ndi.binary_erosion``/``binary_dilation`` with that footprint, about twice as
    fast: the disk is the union of its rows, a row is a 1-D running min (max) filter, and
    the erosion (dilation) by a union is the intersection (union) of the row results,
    each shifted by its row offset.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
    r : int
        Disk radius in pixels.
    erode : bool
        Erosion if True, else dilation.
    """
    rows = morphology.disk(r).sum(axis=1)  # (2r+1,) row lengths, odd
    m8 = np.ascontiguousarray(mask, dtype=bool).view(np.uint8)
    filt = ndi.minimum_filter1d if erode else ndi.maximum_filter1d
    out = np.full(mask.shape, erode, dtype=bool)
    H = mask.shape[0]
    done = {}
    for dy, n in zip(range(-r, r + 1), rows):
        if n not in done:
            done[n] = filt(m8, int(n), axis=1, mode="constant", cval=0).view(bool)
        e = done[n]
        if dy == 0:
            if erode:
                out &= e
            else:
                out |= e
        elif erode:
            if dy > 0:
                out[: H - dy] &= e[dy:]
                out[H - dy :] = False
            else:
                out[-dy:] &= e[: H + dy]
                out[:-dy] = False
        elif dy > 0:
            out[: H - dy] |= e[dy:]
        else:
            out[-dy:] |= e[: H + dy]
    return out


def clean_mask(mask: np.ndarray, r_close: int, r_open: int) -> np.ndarray:
    pad = 2 * r_close + 1
    m = np.pad(mask, pad)
    if r_close > 0:
        m = disk_morphology(disk_morphology(m, r_close, False), r_close, True)
    m = ndi.binary_fill_holes(m[pad:-pad, pad:-pad])
    if r_open > 0:
        m = disk_morphology(disk_morphology(m, r_open, True), r_open, False)
    lab = measure.label(m)
    if lab.max() == 0:
        return np.zeros_like(mask, dtype=bool)
    big = int(np.argmax(np.bincount(lab.ravel())[1:])) + 1
    return lab == big


def block_mean(g, f):
    """``g`` averaged over ``f x f`` blocks, float32; a partial last block row or column is
    averaged over the pixels it has."""
    if f <= 1:
        return g
    H, W = g.shape
    h, w = -(-H // f), -(-W // f)
    out = np.zeros((h, w), dtype=np.float64)
    cnt = np.zeros((h, w), dtype=np.float64)
    for i in range(f):  # row by row: no f-fold temporary of the image
        rows = g[i::f]  # (<= h, W)
        pad = (-W) % f
        r = np.pad(rows, ((0, 0), (0, pad))) if pad else rows
        c = np.pad(np.ones(W), (0, pad)) if pad else np.ones(W)
        out[: rows.shape[0]] += r.reshape(rows.shape[0], w, f).sum(axis=2)
        cnt[: rows.shape[0]] += c.reshape(w, f).sum(axis=1)[None, :]
    return (out / cnt).astype(np.float32)


def upsample_mask(ms, f, shape):
    """A working-size mask (of :func:`block_mean`) back to ``shape``: each working pixel
    becomes its f x f block (the outline, :func:`_outline_at`, runs along the block edges)."""
    if f <= 1:
        return ms
    H, W = shape
    return np.repeat(np.repeat(ms, f, axis=0)[:H], f, axis=1)[:, :W]
