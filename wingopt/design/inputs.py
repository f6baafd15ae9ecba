"""What the designer starts on: a scene file, a kappa CSV, or a wing to show under the margin."""

from __future__ import annotations

from pathlib import Path

from wingopt.io.scenes import load_scene

from .overlay import load_overlay
from .state import DesignState, is_kappa_csv, read_kappa_csv

__all__ = ["load_input"]


def load_input(path, hinge=None):
    """``(start, overlay)`` for the designer's input file (raises ValueError).

    A scene file (``.toml``) or a kappa CSV (a header naming ``kappa``, as the page exports)
    gives a :class:`~wingopt.design.DesignState` to start on and no overlay; an image or an
    outline CSV gives no state and an :class:`~wingopt.design.Overlay` (aligned by its hinges,
    or by the two ``hinge`` points (x, y), anterior first).  ``path=None`` gives ``(None, None)``.

    Examples
    --------
    >>> import os, tempfile
    >>> from wingopt.design import DesignState, load_input
    >>> path = os.path.join(tempfile.mkdtemp(), "kappa.csv")
    >>> with open(path, "w") as fh:
    ...     _ = fh.write(DesignState().with_points([0, 0.5, 1], [0.1, 0.05, 0.1]).kappa_csv())
    >>> start, overlay = load_input(path)
    >>> start.s, start.kappa, overlay
    ((0.0, 0.5, 1.0), (0.1, 0.05, 0.1), None)
    >>> load_input("no-such-scene.toml")
    Traceback (most recent call last):
    ...
    ValueError: no-such-scene.toml: no such file
    """
    if path is None:
        return None, None
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: no such file")
    if p.suffix.lower() == ".toml":
        scene, settings = load_scene(p)
        return DesignState.from_scene(scene, settings), None
    if p.suffix.lower() in (".csv", ".txt") and is_kappa_csv(p):
        s, k = read_kappa_csv(p)
        if abs(s[0]) > 1e-9 or s[-1] <= 0:
            raise ValueError(f"{p}: s must run from 0 to L")
        return DesignState().with_points(s / s[-1], k), None
    return None, load_overlay(p, None if hinge is None else [list(map(float, h)) for h in hinge])
