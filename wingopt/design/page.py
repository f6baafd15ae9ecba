"""The designer page: Panel widgets around two Bokeh figures, and its entry points.

Needs the optional extra ``pip install 'wingopt[design]'`` (Panel, Bokeh).  :func:`app`
returns the page as a Panel layout, :func:`serve` serves one page per browser session.  The
page is a :class:`~wingopt.design.controller.DesignApp` (state, solver and callbacks) around
:class:`~wingopt.design.plots.Plots` (the Bokeh figures) and
:class:`~wingopt.design.widgets.Controls` (the Panel widgets).  All plotting is Bokeh; there
is no hand-written JavaScript.
"""

from __future__ import annotations

import socket
import webbrowser

import panel as pn

# the page's classes and constants (defined in controller, plots, widgets) import from here too
from wingopt.design.controller import FIT_POINTS as FIT_POINTS
from wingopt.design.controller import DesignApp
from wingopt.design.overlay import load_overlay
from wingopt.design.plots import KAPPA_FRAME as KAPPA_FRAME
from wingopt.design.plots import MARGIN_FRAME as MARGIN_FRAME
from wingopt.design.plots import Plots as Plots
from wingopt.design.state import DesignState
from wingopt.design.widgets import LOADED as LOADED
from wingopt.design.widgets import POINTS as POINTS
from wingopt.design.widgets import Controls as Controls

__all__ = ["DesignApp", "app", "serve"]


# ---------------------------------------------------------------------------- entry points
def free_port(address: str = "127.0.0.1") -> int:
    """A TCP port that is free on ``address`` right now."""
    with socket.socket() as sock:
        sock.bind((address, 0))
        return sock.getsockname()[1]


def _initial_state(scene=None) -> DesignState:
    if scene is None:
        return DesignState()
    if isinstance(scene, DesignState):
        return scene
    return DesignState.from_scene(scene)


def app(scene=None, *, overlay=None):
    """The designer as a Panel layout, e.g. in a Jupyter cell: ``wingopt.design.app(scene)``.

    Parameters
    ----------
    scene : Scene or DesignState, optional
        The starting point (default: the Fig. 2(c) kappa as 11 control points, F = 1).
    overlay : Overlay or path, optional
        A wing image or outline to show underneath (and fit).
    """
    pn.extension()
    if overlay is not None and not hasattr(overlay, "margin"):
        overlay = load_overlay(overlay)
    return DesignApp(_initial_state(scene), overlay).layout


def serve(
    scene=None,
    *,
    overlay=None,
    port: int = 0,
    address: str = "127.0.0.1",
    show: bool = False,
    on_ready=None,
):
    """Serve the designer on ``http://address:port/`` until interrupted (blocking).

    ``on_ready(url)`` is called once the server listens (the command line prints the URL).
    """
    state = _initial_state(scene)
    if not port:
        port = free_port(address)

    def session():
        page = DesignApp(state, overlay)
        pn.state.on_session_destroyed(lambda _ctx: page.close())
        return page.layout

    origins = [f"{address}:{port}", f"localhost:{port}", f"127.0.0.1:{port}"]
    server = pn.serve(
        {"/": session},
        port=port,
        address=address,
        websocket_origin=origins,
        show=False,
        start=False,
        title="wingopt design",
    )
    url = f"http://{address}:{server.port}/"
    if on_ready is not None:
        on_ready(url)
    if show:
        server.io_loop.add_callback(lambda: webbrowser.open(url))
    server.start()
    try:
        server.io_loop.start()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0
