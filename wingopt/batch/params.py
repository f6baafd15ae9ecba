"""What a batch's results depend on: :class:`BatchParams`, the input kinds and the table columns."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass

from wingopt.inverse.infer import parse_band, resolve_band
from wingopt.inverse.junctions import parse_numbers
from wingopt.io.morphometrics import MIRROR_MODES

__all__ = [
    "BatchParams",
    "IMAGE_SUFFIXES",
    "CONTOUR_SUFFIXES",
    "TPS_SUFFIXES",
    "THREAD_ENV",
    "WING_COLUMNS",
    "JUNCTION_COLUMNS",
]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")
CONTOUR_SUFFIXES = (".csv", ".txt")
TPS_SUFFIXES = (".tps",)

#: One BLAS/OpenMP thread per worker process: set before numpy is imported there.
THREAD_ENV = {
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "MPLBACKEND": "Agg",
}

#: The wings table, in this column order.
WING_COLUMNS = [
    "file",
    "id",
    "kind",
    "image",
    "record",
    "success",
    "status",
    "message",
    "rebuild_error",
    "equilibrium_error",
    "length",
    "length_units",
    "scale",
    "length_physical",
    "chord",
    "hinge_rule",
    "pressure_lo",
    "pressure_hi",
    "side",
    "mirrored",
    "branch",
    "stable",
    "method",
    "band_kind",
    "identified_fraction",
    "kappa_min",
    "kappa_max",
    "fit_time",
    "time",
    "qc",
    "worker",
]

#: The long junctions table (``junctions.csv`` with ``junctions=``), in this column order.
JUNCTION_COLUMNS = ["file", "landmark", "s", "distance", "s_kappa", "success"]


@dataclass(frozen=True)
class BatchParams:
    """Everything a wing's result depends on (recorded in ``out/batch.json``).

    The fields are the keyword parameters of :func:`~wingopt.batch.infer_many`; they are
    checked here, once, so that a bad value fails before any wing runs.

    Examples
    --------
    >>> from wingopt.batch import BatchParams
    >>> p = BatchParams(pressure=0.5, landmarks=("6", "12"))
    >>> p.method, p.landmarks, p.to_dict()["pressure"]
    ('shape', (6, 12), 0.5)
    >>> BatchParams(mirror="y")
    Traceback (most recent call last):
    ...
    ValueError: mirror must be one of ('auto', 'none', 'x'), got 'y'
    """

    pressure: float = 0.0
    method: str = "shape"
    smoothing: object = "gcv"
    max_rebuild_error: float = 0.02
    mask: str = "auto"
    landmarks: tuple = (6, 12)
    tps: str | None = None
    mirror: str = "auto"
    grid: int = 101
    band: int | str = "auto"
    scale: float | None = None
    curve_points: int = 50
    qc: bool = True
    junctions: tuple | None = None

    def __post_init__(self):
        if self.mirror not in MIRROR_MODES:
            raise ValueError(f"mirror must be one of {MIRROR_MODES}, got {self.mirror!r}")
        if int(self.grid) < 2:
            raise ValueError(f"grid must be at least 2 points, got {self.grid!r}")
        lm = tuple(int(v) for v in self.landmarks)
        if len(lm) != 2:
            raise ValueError(f"landmarks must be two 1-based numbers, got {self.landmarks!r}")
        object.__setattr__(self, "landmarks", lm)
        if self.tps is not None:
            object.__setattr__(self, "tps", os.path.abspath(os.fspath(self.tps)))
        if self.junctions is not None:
            object.__setattr__(self, "junctions", parse_numbers(self.junctions, name="junctions"))
        if self.band == "auto":  # the envelope with the default method
            object.__setattr__(self, "band", resolve_band(self.band, self.method))
        if (
            parse_band(self.band)[0] == "envelope" and self.method != "shape"
        ):  # fails here, not in every wing
            raise ValueError(
                f"band='envelope' bounds the shape fit of method 'shape'; method {self.method!r} "
                "has no envelope (use band='bootstrap')"
            )
        if self.scale is not None and not float(self.scale) > 0:
            raise ValueError(f"scale must be > 0 (units per pixel), got {self.scale!r}")

    def to_dict(self) -> dict:
        """The fields as plain JSON-ready values (lists for the tuples)."""
        d = asdict(self)
        d["landmarks"] = list(self.landmarks)
        d["junctions"] = None if self.junctions is None else list(self.junctions)
        return d
