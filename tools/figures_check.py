"""Compare the gallery's committed figures (docs/figures) with freshly made ones.

Usage: ``python tools/figures_check.py FRESH [COMMITTED]`` -- FRESH is a ``wingopt reproduce
--out`` folder (``FRESH/<script>/<figure>.png``), COMMITTED defaults to ``docs/figures``.
Every committed figure whose script ran (its folder exists in FRESH) must exist there with the
same size in pixels and close pixels (:func:`differs`); figures of scripts that were skipped
(no wing images) are listed, not failed. Exit 1 with one line per stale figure.
``bash tools/docs.sh --reproduce`` refreshes docs/figures from such a run.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from matplotlib.image import imread

#: A figure is current when at most this fraction of its pixels differ by more than
#: :data:`PIXEL_STEP` in some channel (antialiasing and last-bit differences of a solve move
#: a few edge pixels; a changed curve, label or layout moves far more).
MAX_CHANGED_FRACTION = 0.002
PIXEL_STEP = 0.25


def differs(a: Path, b: Path) -> str | None:
    """Why PNG ``a`` is not ``b`` (None when they match: same size, close pixels).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import matplotlib.pyplot as plt
    >>> d = Path(tempfile.mkdtemp())
    >>> img = np.zeros((20, 30, 3)); plt.imsave(d / "a.png", img); plt.imsave(d / "b.png", img)
    >>> differs(d / "a.png", d / "b.png") is None
    True
    >>> plt.imsave(d / "c.png", np.zeros((20, 31, 3)))
    >>> differs(d / "a.png", d / "c.png")
    'size 30 x 20 px, fresh 31 x 20 px'
    """
    x, y = imread(a), imread(b)
    if x.shape[:2] != y.shape[:2]:
        return f"size {x.shape[1]} x {x.shape[0]} px, fresh {y.shape[1]} x {y.shape[0]} px"
    x, y = x[..., :3].astype(float), y[..., :3].astype(float)
    changed = float(np.mean(np.max(np.abs(x - y), axis=-1) > PIXEL_STEP))
    if changed > MAX_CHANGED_FRACTION:
        return f"{changed:.1%} of the pixels differ"
    return None


def check(fresh: Path, committed: Path) -> tuple[list[str], list[str]]:
    """``(stale, not_made)``: one line per committed figure that differs from the fresh one,
    and the committed figures whose script made nothing in ``fresh`` (skipped)."""
    stale, not_made = [], []
    for fig in sorted(committed.glob("*/*.png")):
        folder = fresh / fig.parent.name
        if not folder.is_dir():
            not_made.append(str(fig.relative_to(committed)))
            continue
        new = folder / fig.name
        if not new.is_file():
            stale.append(f"{fig.relative_to(committed)}: the script no longer writes it")
            continue
        why = differs(fig, new)
        if why:
            stale.append(f"{fig.relative_to(committed)}: {why}")
    return stale, not_made


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    fresh = Path(argv[0])
    committed = (
        Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parents[1] / "docs" / "figures"
    )
    stale, not_made = check(fresh, committed)
    for line in stale:
        print(f"figures_check: stale: {line}", file=sys.stderr)
    if not_made:
        print(f"figures_check: not made in {fresh} (skipped): {', '.join(not_made)}")
    if stale:
        print(
            f"figures_check: {len(stale)} committed figure(s) differ from a fresh run; "
            "refresh them with bash tools/docs.sh --reproduce",
            file=sys.stderr,
        )
        return 1
    print(f"figures_check: every committed figure made in {fresh} matches it")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
