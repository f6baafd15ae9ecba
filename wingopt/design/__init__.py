"""wingopt design: an interactive kappa designer in the browser or a Jupyter cell.

``wingopt design [IMAGE|CSV|SCENE.toml] [--port P] [--open]`` serves the page on
127.0.0.1; ``wingopt.design.app(scene)`` returns the same page as a Panel layout.

The page needs the optional extra ``pip install 'wingopt[design]'`` (Panel and
Bokeh).  This package imports them only when a page is built, so ``import
wingopt`` and ``import wingopt.design`` work without them; the state, export
and coalescing solver (:mod:`~wingopt.design.state`, :mod:`~wingopt.design.live`)
are plain Python.
"""

from __future__ import annotations

from .inputs import load_input
from .live import CoalescingSolver, display_curve, live_solve
from .overlay import Overlay, load_overlay
from .state import DesignState, KappaError, parse_kappa_text

__all__ = [
    "app",
    "serve",
    "DesignState",
    "KappaError",
    "CoalescingSolver",
    "live_solve",
    "require_extra",
    "EXTRA_HINT",
    "load_input",
    "load_overlay",
    "Overlay",
    "parse_kappa_text",
    "display_curve",
]

EXTRA_HINT = "pip install 'wingopt[design]'"


def require_extra() -> None:
    """Raise ImportError with the install command when Panel or Bokeh is missing.

    Examples
    --------
    >>> from wingopt.design import EXTRA_HINT, require_extra
    >>> try:
    ...     require_extra()
    ...     ready = True                          # Panel and Bokeh are installed
    ... except ImportError as exc:
    ...     ready = EXTRA_HINT in str(exc)        # the message says how to install them
    >>> ready
    True
    """
    missing = []
    for name in ("panel", "bokeh"):
        try:
            __import__(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise ImportError(
            f"the designer needs {' and '.join(missing)} (the optional 'design' extra); "
            f"install it with: {EXTRA_HINT}"
        )


def app(scene=None, **kwargs):
    """The designer as a Panel layout, e.g. in a Jupyter cell (see :func:`wingopt.design.page.app`).

    ``scene`` (a :class:`~wingopt.Scene` or :class:`DesignState`) is the starting point;
    ``overlay=`` (an :class:`Overlay` or a path) a wing to show underneath and fit.  Needs
    Panel and Bokeh (:func:`require_extra`).

    Examples
    --------
    Importing Panel takes seconds, so the example is not run as a test (the test suite builds
    the page):

    >>> import wingopt
    >>> layout = wingopt.design.app(wingopt.Scene(stiffness=wingopt.profiles.two_bump()))  # doctest: +SKIP
    >>> type(layout).__name__                                                            # doctest: +SKIP
    'Row'
    """
    require_extra()
    from .page import app as _app

    return _app(scene, **kwargs)


def serve(scene=None, **kwargs):
    """Serve the designer on ``http://address:port/`` until interrupted (blocking; see
    :func:`wingopt.design.page.serve`), as ``wingopt design`` does.

    Examples
    --------
    Serving blocks until Ctrl-C, so the example is not run as a test (the test suite serves
    the page to a headless browser):

    >>> import wingopt
    >>> wingopt.design.serve(wingopt.Scene(stiffness=wingopt.profiles.two_bump()), port=5006,
    ...                      on_ready=print)                                     # doctest: +SKIP
    http://127.0.0.1:5006/
    0
    """
    require_extra()
    from .page import serve as _serve

    return _serve(scene, **kwargs)
