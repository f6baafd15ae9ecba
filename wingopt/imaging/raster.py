"""Raster operations of the segmentation: disk morphology, clean-up, block averaging and back.

- :func:`disk_morphology` -- erosion or dilation by a disk, row-decomposed;
- :func:`clean_mask` -- closing, hole filling, opening, largest component;
- :func:`fill_holes` / :func:`interior` -- hole filling and the 4-neighbour erosion, as
  ``scipy.ndimage`` has them, by labelling and by slices;
- :func:`block_mean` / :func:`upsample_mask` -- an image to its working size and a working
  mask back to full size.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi
from skimage import measure, morphology

__all__ = [
    "disk_morphology",
    "clean_mask",
    "fill_holes",
    "interior",
    "block_mean",
    "upsample_mask",
]


def _row_runs(m: np.ndarray, lengths, erode: bool) -> dict:
    """The running min (``erode``) or max of ``m`` along its rows over each odd length in
    ``lengths``, outside the image 0: length -> bool array.

    Exactly ``ndi.minimum_filter1d`` / ``maximum_filter1d(m, n, axis=1, mode="constant",
    cval=0)``, by a chain of shifted ANDs (ORs): a window of length n + 2 centred at j is the
    union of those of length n centred at j - 1 and j + 1 (for n >= 3; length 3 is the pixel
    and its two neighbours)."""
    op = np.logical_and if erode else np.logical_or
    out = {1: m}
    top = max(lengths)
    if top < 3:
        return out
    e = np.zeros_like(m)
    op(op(m[:, :-2], m[:, 1:-1]), m[:, 2:], out=e[:, 1:-1])
    if not erode:  # the end pixels' windows reach outside (0): their in-image neighbours
        e[:, 0] = m[:, 0] | m[:, 1] if m.shape[1] > 1 else m[:, 0]
        e[:, -1] = m[:, -1] | m[:, -2] if m.shape[1] > 1 else m[:, -1]
    out[3] = e
    n = 3
    while n < top:
        f = np.zeros_like(m)
        op(e[:, :-2], e[:, 2:], out=f[:, 1:-1])
        if not erode:  # (the windows centred on the end pixels: their inner neighbour's holds them)
            f[:, 0] = e[:, 1] if m.shape[1] > 1 else e[:, 0]
            f[:, -1] = e[:, -2] if m.shape[1] > 1 else e[:, -1]
        e, n = f, n + 2
        out[n] = e
    return out


def disk_morphology(mask: np.ndarray, r: int, erode: bool) -> np.ndarray:
    """Binary erosion (or dilation) by ``skimage.morphology.disk(r)``, outside the image 0.

    Exactly ``ndi.binary_erosion``/``binary_dilation`` with that footprint, several times as
    fast: the disk is the union of its rows, a row is a 1-D running min (max) (:func:`_row_runs`),
    and the erosion (dilation) by a union is the intersection (union) of the row results,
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
    m = np.ascontiguousarray(mask, dtype=bool)
    runs = _row_runs(m, set(rows.tolist()), erode)
    out = np.full(mask.shape, erode, dtype=bool)
    H = mask.shape[0]
    for dy, n in zip(range(-r, r + 1), rows.tolist()):
        e = runs[n]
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


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """``ndi.binary_fill_holes(mask)`` of a 2-D mask, by one labelling of its background: the
    background components (4-connected) that do not reach the image's edge are filled."""
    lab, n = ndi.label(~mask)
    if n == 0:
        return np.ones(mask.shape, dtype=bool)
    outside = np.zeros(n + 1, dtype=bool)
    outside[lab[0]] = outside[lab[-1]] = outside[lab[:, 0]] = outside[lab[:, -1]] = True
    outside[0] = False
    return ~outside[lab]


def interior(mask: np.ndarray, border: bool) -> np.ndarray:
    """``ndi.binary_erosion(mask, border_value=border)`` of a 2-D bool mask (the 4-neighbour
    cross): the pixels whose four neighbours are in the mask too (outside the image counts as
    ``border``)."""
    m = np.asarray(mask, dtype=bool)
    e = m.copy()
    e[1:] &= m[:-1]
    e[:-1] &= m[1:]
    e[:, 1:] &= m[:, :-1]
    e[:, :-1] &= m[:, 1:]
    if not border:
        e[0] = e[-1] = False
        e[:, 0] = e[:, -1] = False
    return e


def clean_mask(mask: np.ndarray, r_close: int, r_open: int) -> np.ndarray:
    pad = 2 * r_close + 1
    m = np.pad(mask, pad)
    if r_close > 0:
        m = disk_morphology(disk_morphology(m, r_close, False), r_close, True)
    m = fill_holes(m[pad:-pad, pad:-pad])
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
