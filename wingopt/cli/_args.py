"""Argument types shared by the wingopt commands (``infer``, ``batch``, ``design``)."""
from __future__ import annotations

import argparse

__all__ = ["point", "index_pair"]


def point(text) -> tuple[float, float]:
    """``"X,Y"`` -> (x, y); a pair of numbers passes through."""
    try:
        x, y = (float(v) for v in (text.split(",") if isinstance(text, str) else text))
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected X,Y (two numbers), got {text!r}") from None
    return (x, y)


def index_pair(text) -> tuple[int, int]:
    """``"I,J"`` -> (i, j); a pair of integers passes through."""
    try:
        i, j = (int(v) for v in (text.split(",") if isinstance(text, str) else text))
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected I,J (two integers), got {text!r}") from None
    return (i, j)
