"""Plotting: figures drawn from results (matplotlib loads only when something is drawn).

- :mod:`.diagram`: bifurcation diagrams (:meth:`wingopt.Diagram.plot`).
"""
__all__: list = []
