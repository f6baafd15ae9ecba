"""Plotting: figures drawn from results (matplotlib loads only when something is drawn).

- :mod:`.diagram`: bifurcation diagrams (:meth:`wingopt.Diagram.plot`).
- :mod:`.envelope`: the kappa envelope, a shaded bound per stretch (:func:`.envelope.draw_envelope`).
"""

import importlib

__all__: list = []

#: The drawing modules, imported on first attribute access (``wingopt.plotting.diagram``), so
#: that importing a module which draws on request does not load matplotlib.
_SUBMODULES = ("diagram", "envelope")


def __getattr__(name):
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
