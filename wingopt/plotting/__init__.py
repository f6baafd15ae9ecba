"""Plotting: figures drawn from results (matplotlib loads only when something is drawn).

- :mod:`.diagram`: bifurcation diagrams (:meth:`wingopt.Diagram.plot`).
- :mod:`.envelope`: the kappa envelope, a shaded bound per stretch (:func:`.envelope.draw_envelope`).
"""

__all__: list = []
