"""tpsDig landmark files: read, write, and hinge points from landmarks.

Format (tpsDig, Rohlf)::

    LM=12              number of landmarks, then one "x y" line each
    290. 108.
    ...
    CURVES=1           optional: number of curves, then for each
    POINTS=40          its number of points and one "x y" line each
    ...
    IMAGE=63001.jpg    optional keys, any order, ending the record
    ID=0
    SCALE=0.0123       optional: length units per pixel

Coordinates: tpsDig measures ``y`` from the BOTTOM of the image (y up), in
pixels.  :func:`to_pixels` converts to image (row-down) pixel coordinates
``(column, row) = (x, H - y)`` given the image height ``H``.  Files written by
other tools (ml-morph's ``tps-example.tps``, for one) may already hold row-down
pixel coordinates; check by plotting, and pass ``y_up=False`` then.

This module imports nothing from the rest of wingopt.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "TpsRecord",
    "read_tps",
    "write_tps",
    "to_pixels",
    "from_pixels",
    "find_record",
    "hinge_from_landmarks",
    "LandmarkHinge",
    "MLMORPH_HINGE",
]

#: 1-based ml-morph landmark numbers that seed the hinge cut of a Drosophila wing.
#: No ml-morph landmark lies on the wing base (it runs off the frame): 6 is the
#: basal-most point on the costa (anterior margin, near the humeral break) and 12
#: the basal-most vein landmark behind it.  With ``mode="line"`` the cut is the
#: line through 6 and 12, extended to the posterior margin.
MLMORPH_HINGE = (6, 12)


@dataclass(frozen=True)
class TpsRecord:
    """One specimen of a TPS file.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.io.tps import TpsRecord
    >>> rec = TpsRecord(index=0, id="7", image="63007.jpg", landmarks=np.array([[10.0, 20.0]]),
    ...                 scale=0.01)
    >>> rec.landmarks.shape, rec.scale, rec.curves
    ((1, 2), 0.01, ())

    Attributes
    ----------
    index : int
        Position of the record in the file (0-based).
    id : str or None
        The ``ID=`` value.
    image : str or None
        The ``IMAGE=`` value (a file name).
    landmarks : ndarray, shape (n, 2)
        Landmark coordinates as stored (tpsDig: pixels, y up).
    curves : tuple of ndarray, each shape (p, 2)
        The ``CURVES=``/``POINTS=`` point lists, as stored.
    scale : float or None
        The ``SCALE=`` value (units per pixel).
    extra : dict
        Other ``KEY=value`` lines (e.g. ``COMMENT``), as strings.
    """

    index: int
    id: str | None
    image: str | None
    landmarks: np.ndarray
    curves: tuple = ()
    scale: float | None = None
    extra: dict = field(default_factory=dict, compare=False)


def _parse_xy(lines, k, n, path, what):
    if k + n > len(lines):
        raise ValueError(
            f"path: {path!r} ends inside {what} (expected {n} 'x y' lines after line {k})"
        )
    out = np.empty((n, 2))
    for i in range(n):
        parts = lines[k + i].replace(",", " ").split()
        try:
            out[i] = [float(parts[0]), float(parts[1])]
        except (ValueError, IndexError):
            raise ValueError(
                f"path: line {k + i + 1} of {path!r} is not 'x y' in {what}: {lines[k + i]!r}"
            ) from None
    if not np.all(np.isfinite(out)):
        raise ValueError(f"path: {what} in {path!r} (from line {k + 1}) has non-finite coordinates")
    return out


def _int_value(key, val, lineno, path):
    try:
        n = int(val)
    except ValueError:
        raise ValueError(
            f"path: line {lineno} of {path!r}: {key}= needs an integer, got {val!r}"
        ) from None
    if n < 0:
        raise ValueError(f"path: line {lineno} of {path!r}: {key}= must be >= 0, got {n}")
    return n


def read_tps(path) -> list[TpsRecord]:
    """Read a tpsDig file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    list of TpsRecord
        In file order; coordinates as stored (see :func:`to_pixels`).

    Raises
    ------
    ValueError
        Missing/empty file, 3-D landmarks (``LM3=``), a count that does not match
        the lines that follow, or unparsable coordinates (the message names the line).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from wingopt.io.tps import TpsRecord, read_tps, write_tps
    >>> path = os.path.join(tempfile.mkdtemp(), "two.tps")
    >>> write_tps(path, [TpsRecord(index=0, id="0", image="a.jpg",
    ...                            landmarks=np.array([[1.0, 2.0], [3.0, 4.0]]))])
    >>> [(r.image, r.landmarks.tolist()) for r in read_tps(path)]
    [('a.jpg', [[1.0, 2.0], [3.0, 4.0]])]
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"path: no such file {path!r}")
    with open(path, encoding="utf-8", errors="replace") as fh:
        lines = [ln.strip() for ln in fh]
    records = []
    cur = None
    k = 0

    def finish():
        if cur is not None:
            records.append(
                TpsRecord(
                    len(records),
                    cur["id"],
                    cur["image"],
                    cur["lm"],
                    tuple(cur["curves"]),
                    cur["scale"],
                    cur["extra"],
                )
            )

    while k < len(lines):
        line = lines[k]
        if not line:
            k += 1
            continue
        key, sep, val = line.partition("=")
        key = key.strip().upper()
        val = val.strip()
        if not sep:
            raise ValueError(f"path: line {k + 1} of {path!r}: expected KEY=value, got {line!r}")
        if key == "LM3":
            raise ValueError(f"path: {path!r} holds 3-D landmarks (LM3=); only 2-D is supported")
        if key == "LM":
            finish()
            n = _int_value(key, val, k + 1, path)
            cur = {
                "id": None,
                "image": None,
                "curves": [],
                "scale": None,
                "extra": {},
                "lm": _parse_xy(lines, k + 1, n, path, f"LM={n} (line {k + 1})"),
            }
            k += n + 1
            continue
        if cur is None:
            raise ValueError(f"path: line {k + 1} of {path!r}: {key}= before the first LM=")
        if key == "CURVES":
            nc = _int_value(key, val, k + 1, path)
            k += 1
            for c in range(nc):
                while k < len(lines) and not lines[k]:
                    k += 1
                pk, _, pv = lines[k].partition("=") if k < len(lines) else ("", "", "")
                if pk.strip().upper() != "POINTS":
                    raise ValueError(
                        f"path: line {k + 1} of {path!r}: expected POINTS= for "
                        f"curve {c + 1} of {nc}"
                    )
                npnt = _int_value("POINTS", pv.strip(), k + 1, path)
                cur["curves"].append(
                    _parse_xy(lines, k + 1, npnt, path, f"curve {c + 1} (line {k + 1})")
                )
                k += npnt + 1
            continue
        if key == "IMAGE":
            cur["image"] = val
        elif key == "ID":
            cur["id"] = val
        elif key == "SCALE":
            try:
                cur["scale"] = float(val)
            except ValueError:
                raise ValueError(
                    f"path: line {k + 1} of {path!r}: SCALE= needs a number, got {val!r}"
                ) from None
        else:
            cur["extra"][key] = val
        k += 1
    finish()
    if not records:
        raise ValueError(f"path: no LM= records in {path!r} (empty or not a TPS file)")
    return records


def _fmt(v):
    return f"{v:.5f}".rstrip("0").rstrip(".") if np.isfinite(v) else str(v)


def write_tps(path, records) -> None:
    """Write records in tpsDig format (landmarks, curves, IMAGE, ID, SCALE, extra keys).

    Parameters
    ----------
    path : str or path-like
    records : iterable of TpsRecord

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from wingopt.io.tps import TpsRecord, write_tps
    >>> path = os.path.join(tempfile.mkdtemp(), "one.tps")
    >>> write_tps(path, [TpsRecord(0, "0", "a.jpg", np.array([[290.0, 108.5]]),
    ...                            curves=(np.array([[0.0, 0.0], [1.0, 2.0]]),), scale=0.0123)])
    >>> print(open(path).read())
    LM=1
    290 108.5
    CURVES=1
    POINTS=2
    0 0
    1 2
    IMAGE=a.jpg
    ID=0
    SCALE=0.0123
    <BLANKLINE>
    """
    out = []
    for r in records:
        if not isinstance(r, TpsRecord):
            raise TypeError(f"records must hold TpsRecord objects, got {type(r).__name__}")
        lm = np.asarray(r.landmarks, dtype=float).reshape(-1, 2)
        out.append(f"LM={lm.shape[0]}")
        out += [f"{_fmt(x)} {_fmt(y)}" for x, y in lm]
        if r.curves:
            out.append(f"CURVES={len(r.curves)}")
            for c in r.curves:
                c = np.asarray(c, dtype=float).reshape(-1, 2)
                out.append(f"POINTS={c.shape[0]}")
                out += [f"{_fmt(x)} {_fmt(y)}" for x, y in c]
        if r.image is not None:
            out.append(f"IMAGE={r.image}")
        if r.id is not None:
            out.append(f"ID={r.id}")
        if r.scale is not None:
            out.append(f"SCALE={r.scale!r}")
        out += [f"{k}={v}" for k, v in r.extra.items()]
    with open(os.fspath(path), "w", encoding="utf-8") as fh:
        fh.write("\n".join(out) + "\n")


def to_pixels(xy, image_height: float | None, *, y_up: bool = True) -> np.ndarray:
    """TPS coordinates to image pixel coordinates ``(column, row)``, rows growing down.

    Parameters
    ----------
    xy : array_like, shape (n, 2)
    image_height : float
        Image height ``H`` in pixels (needed when ``y_up``): ``row = H - y``.
    y_up : bool
        True for tpsDig's convention (y from the image bottom); False if the file
        already holds row-down pixel coordinates.

    Examples
    --------
    >>> from wingopt.io.tps import to_pixels
    >>> to_pixels([[290.0, 108.0], [10.0, 0.0]], image_height=480).tolist()
    [[290.0, 372.0], [10.0, 480.0]]
    >>> to_pixels([[290.0, 108.0]], None, y_up=False).tolist()
    [[290.0, 108.0]]
    """
    p = np.array(xy, dtype=float).reshape(-1, 2)
    if y_up:
        if image_height is None:
            raise ValueError("image_height is needed to convert y-up TPS coordinates to pixels")
        p[:, 1] = float(image_height) - p[:, 1]
    return p


def from_pixels(xy, image_height: float | None, *, y_up: bool = True) -> np.ndarray:
    """Inverse of :func:`to_pixels` (the map is its own inverse).

    Examples
    --------
    >>> from wingopt.io.tps import from_pixels, to_pixels
    >>> from_pixels(to_pixels([[290.0, 108.0]], 480), 480).tolist()
    [[290.0, 108.0]]
    """
    return to_pixels(xy, image_height, y_up=y_up)


def find_record(records, image) -> TpsRecord:
    """The record whose ``IMAGE=`` matches ``image`` (a path or name; compared by the
    file-name stem, and by the trailing digits, so ``drosophila_63001.jpg`` finds
    ``IMAGE=63001.jpg``).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.io.tps import TpsRecord, find_record
    >>> recs = [TpsRecord(i, str(i), f"6300{i}.jpg", np.zeros((1, 2))) for i in (1, 2)]
    >>> find_record(recs, "wings/drosophila_63002.png").image
    '63002.jpg'
    >>> find_record(recs, "63009.png")
    Traceback (most recent call last):
    ...
    ValueError: image: no TPS record with IMAGE= matching '63009' (2 named records)
    """
    stem = os.path.splitext(os.path.basename(os.fspath(image)))[0]
    named = [r for r in records if r.image is not None]
    for r in named:
        if os.path.splitext(os.path.basename(r.image))[0] == stem:
            return r
    m = re.search(r"(\d+)$", stem)
    if m:
        hits = [
            r
            for r in named
            if re.fullmatch(
                r"\D*0*" + str(int(m.group(1))), os.path.splitext(os.path.basename(r.image))[0]
            )
        ]
        if len(hits) == 1:
            return hits[0]
    raise ValueError(
        f"image: no TPS record with IMAGE= matching {stem!r} ({len(named)} named records)"
    )


def hinge_from_landmarks(
    record: TpsRecord, numbers=MLMORPH_HINGE, image_height=None, *, y_up: bool = True
) -> np.ndarray:
    """Hinge points (anterior, posterior) from two landmarks of a record.

    Parameters
    ----------
    record : TpsRecord
    numbers : (int, int)
        1-based landmark numbers (as tpsDig numbers them), anterior first.
    image_height : float, optional
        Image height in pixels; required when ``y_up``.
    y_up : bool
        Whether the record's y runs up from the image bottom (see :func:`to_pixels`).

    Returns
    -------
    ndarray, shape (2, 2)
        Image pixel coordinates ``(column, row)``.

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.io.tps import TpsRecord, hinge_from_landmarks
    >>> rec = TpsRecord(0, "0", "a.jpg", np.array([[10.0, 400.0], [50.0, 300.0], [12.0, 100.0]]))
    >>> hinge_from_landmarks(rec, (1, 3), image_height=480).tolist()
    [[10.0, 80.0], [12.0, 380.0]]
    >>> hinge_from_landmarks(rec, (1, 4), image_height=480)
    Traceback (most recent call last):
    ...
    ValueError: numbers: landmark 4 out of range 1..3 (1-based) in record 0 (IMAGE=a.jpg)
    """
    if not isinstance(record, TpsRecord):
        raise TypeError(f"record must be a TpsRecord, got {type(record).__name__}")
    try:
        i, j = (int(q) for q in numbers)
    except (TypeError, ValueError):
        raise TypeError(f"numbers must be two landmark numbers, got {numbers!r}") from None
    n = record.landmarks.shape[0]
    for q in (i, j):
        if not 1 <= q <= n:
            raise ValueError(
                f"numbers: landmark {q} out of range 1..{n} (1-based) "
                f"in record {record.index} (IMAGE={record.image})"
            )
    if i == j:
        raise ValueError(f"numbers: the two hinge landmarks must differ, got {i} twice")
    return to_pixels(record.landmarks[[i - 1, j - 1]], image_height, y_up=y_up)


@dataclass(frozen=True)
class LandmarkHinge:
    """A hinge given by two landmarks of a TPS file, for ``wingopt.imaging.margin.load_margin(hinge=...)``.

    ``load_margin`` calls :meth:`points` with the image path and shape, then snaps
    each point to the nearest outline point within ``tolerance`` pixels (landmarks
    on the wing base lie on veins, a few pixels inside the traced outline).

    Attributes
    ----------
    tps : str or list of TpsRecord
        The TPS file (or its records).
    numbers : (int, int)
        1-based landmark numbers, anterior first (default :data:`MLMORPH_HINGE`).
    y_up : bool
        TPS y from the image bottom (tpsDig) or already row-down.
    mode : {"line", "points"}
        "points": the two landmarks are the hinge ends (snapped to the outline);
        "line": they seed the cut -- the hinge ends are where the line through
        them crosses the outline: the crossing nearest the first landmark, and
        the first crossing beyond the second (:func:`wingopt.imaging.hinge.hinge_from_line`).
    tolerance : float
        Largest landmark-to-outline distance accepted, pixels ("points" mode;
        landmarks lie on veins, a few pixels inside the traced outline).

    Examples
    --------
    >>> import numpy as np
    >>> from wingopt.io.tps import LandmarkHinge, TpsRecord
    >>> rec = TpsRecord(0, "0", "63001.jpg", np.array([[10.0, 400.0], [12.0, 100.0]]))
    >>> hinge = LandmarkHinge([rec], numbers=(1, 2), mode="points")
    >>> hinge.points("images/63001.png", image_shape=(480, 640)).tolist()
    [[10.0, 80.0], [12.0, 380.0]]
    """

    tps: object
    numbers: tuple = MLMORPH_HINGE
    y_up: bool = True
    mode: str = "line"
    tolerance: float = 25.0

    def __post_init__(self):
        if self.mode not in ("line", "points"):
            raise ValueError(f"mode must be 'line' or 'points', got {self.mode!r}")

    def points(self, image_path, image_shape) -> np.ndarray:
        """The hinge points (column, row) of the image at ``image_path`` (its record's landmarks)."""
        recs = read_tps(self.tps) if isinstance(self.tps, (str, os.PathLike)) else list(self.tps)
        rec = find_record(recs, image_path)
        return hinge_from_landmarks(rec, self.numbers, image_shape[0], y_up=self.y_up)
