"""I/O layer: scene files (TOML) and, later, morphometrics tables.

:func:`load_scene` reads a scene file and says which file and key is wrong.
"""

from .scenes import load_scene, parse_scene

__all__ = ["load_scene", "parse_scene"]
