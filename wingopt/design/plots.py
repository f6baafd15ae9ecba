"""The designer's two Bokeh figures: the margin (with a wing underneath) and kappa(s).

Needs Bokeh (the optional extra ``pip install 'wingopt[design]'``); imported only when a
page is built.  :class:`Plots` owns the figures and their data sources and draws into
them; it knows nothing of widgets or of the solver (:mod:`~wingopt.design.controller`).
"""

from __future__ import annotations

import numpy as np
import panel as pn
from bokeh.models import BoxZoomTool, ColumnDataSource, PointDrawTool
from bokeh.plotting import figure

from wingopt.design.state import KAPPA_MAX, KAPPA_MIN

__all__ = ["Plots", "MARGIN_FRAME", "KAPPA_FRAME", "STABLE", "UNSTABLE"]

STABLE, UNSTABLE = "#1b9e77", "#d95f02"
# plot frames in screen pixels: the page fits a 1280 x 800 window (sidebar 300 px)
MARGIN_FRAME = (470, 400)
KAPPA_FRAME = (300, 400)


class Plots:
    """The margin and kappa figures, their data sources and their Panel panes.

    Parameters
    ----------
    overlay : wingopt.design.overlay.Overlay, optional
        A traced wing drawn under the margin (image, outline and traced margin).
    """

    def __init__(self, overlay=None):
        self._build_margin(overlay)
        self._build_kappa()
        self.margin_pane = pn.pane.Bokeh(self.margin_fig)
        self.kappa_pane = pn.pane.Bokeh(self.kappa_fig)
        self.draw_overlay(overlay)

    def _build_margin(self, overlay):
        m = figure(
            frame_width=MARGIN_FRAME[0],
            frame_height=MARGIN_FRAME[1],
            title="margin",
            tools="pan,wheel_zoom,reset,save",
            name="margin-plot",
            x_range=(-0.45, 0.75),
            y_range=(-0.12, 0.75),
        )
        m.add_tools(BoxZoomTool(match_aspect=True))
        self.image_src = ColumnDataSource(dict(image=[], x=[], y=[], dw=[], dh=[]), name="image")
        m.image(
            image="image",
            x="x",
            y="y",
            dw="dw",
            dh="dh",
            source=self.image_src,
            palette="Greys256",
            alpha=0.6,
            level="image",
        )
        self.outline_src = ColumnDataSource(dict(x=[], y=[]), name="outline")
        m.line("x", "y", source=self.outline_src, color="#999999", line_width=1, line_dash="dotted")
        self.trace_src = ColumnDataSource(dict(x=[], y=[]), name="trace")
        m.line(
            "x",
            "y",
            source=self.trace_src,
            color="#ff7f00",
            line_width=2.5,
            alpha=0.9,
            **({"legend_label": "traced margin"} if overlay is not None else {}),
        )
        self.eq_src = ColumnDataSource(dict(xs=[], ys=[], color=[]), name="equilibria")
        m.multi_line(
            "xs", "ys", source=self.eq_src, color="color", line_dash="dashed", line_width=1.5
        )
        self.margin_src = ColumnDataSource(dict(x=[], y=[]), name="margin")
        m.line(
            "x", "y", source=self.margin_src, color="black", line_width=2.5, legend_label="margin"
        )
        self.hinge_src = ColumnDataSource(dict(x=[0.0, 0.0], y=[0.0, 0.0]), name="hinges")
        m.scatter("x", "y", source=self.hinge_src, marker="triangle", size=10, color="black")
        m.legend.location = "top_left"
        m.legend.background_fill_alpha = 0.6
        self.margin_fig = m
        self.set_ranges(-0.45, 0.75, -0.12, 0.75)

    def _build_kappa(self):
        k = figure(
            frame_width=KAPPA_FRAME[0],
            frame_height=KAPPA_FRAME[1],
            y_axis_type="log",
            title="kappa(s) / (F L^2), log scale",
            tools="pan,wheel_zoom,reset,save",
            name="kappa-plot",
            x_range=(-0.03, 1.03),
            y_range=(3e-3, 1.0),
            x_axis_label="s / L",
        )
        # the fit's envelope: one box per stretch, lower to upper bound of kappa's harmonic mean
        self.envelope_src = ColumnDataSource(
            dict(left=[], right=[], bottom=[], top=[], color=[], identified=[]),
            name="kappa-envelope",
        )
        k.quad(
            left="left",
            right="right",
            bottom="bottom",
            top="top",
            source=self.envelope_src,
            fill_color="color",
            fill_alpha=0.3,
            line_color="color",
            line_alpha=0.6,
            legend_label="fit's envelope (green: identified)",
        )
        k.legend.location = "bottom_left"
        k.legend.background_fill_alpha = 0.5
        k.legend.label_text_font_size = "8pt"
        self.curve_src = ColumnDataSource(dict(s=[], k=[]), name="kappa-curve")
        k.line("s", "k", source=self.curve_src, color="black", line_width=2)
        self.pts_src = ColumnDataSource(dict(s=[], k=[]), name="kappa-points")
        r = k.scatter("s", "k", source=self.pts_src, size=11, color="#e7298a", line_color="black")
        drag = PointDrawTool(renderers=[r], add=False, drag=True, description="drag control points")
        k.add_tools(drag)
        k.toolbar.active_drag = drag
        self.kappa_fig = k

    # ------------------------------------------------------------------ margin plot
    def draw_overlay(self, ov):
        """The traced wing (margin, outline, image) under the margin; the view fits it."""
        if ov is None:
            return
        self.trace_src.data = dict(x=ov.margin[:, 0], y=ov.margin[:, 1])
        if ov.outline is not None:
            self.outline_src.data = dict(x=ov.outline[:, 0], y=ov.outline[:, 1])
        x0, y0, w, h = ov.extent
        if ov.image is not None:
            self.image_src.data = dict(image=[ov.image], x=[x0], y=[y0], dw=[w], dh=[h])
        self.set_ranges(x0, x0 + w, y0, y0 + h)

    def set_ranges(self, x0, x1, y0, y1):
        """Show at least [x0, x1] x [y0, y1] to scale: one data unit is as many pixels in x as
        in y (the shorter side is widened about its centre)."""
        fw, fh = MARGIN_FRAME
        per_px = max((x1 - x0) / fw, (y1 - y0) / fh)
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        xr, yr = self.margin_fig.x_range, self.margin_fig.y_range
        xr.start, xr.end = cx - 0.5 * per_px * fw, cx + 0.5 * per_px * fw
        yr.start, yr.end = cy - 0.5 * per_px * fh, cy + 0.5 * per_px * fh

    def grow_ranges(self, x, y):
        """Widen the margin plot's ranges (never shrink them) so the whole margin shows, to scale."""
        pad = 0.05
        xr, yr = self.margin_fig.x_range, self.margin_fig.y_range
        x0, x1 = min(xr.start, float(np.min(x)) - pad), max(xr.end, float(np.max(x)) + pad)
        y0, y1 = min(yr.start, float(np.min(y)) - pad), max(yr.end, float(np.max(y)) + pad)
        if (x0, x1, y0, y1) != (xr.start, xr.end, yr.start, yr.end):
            self.set_ranges(x0, x1, y0, y1)

    def draw_margin(self, x, y, end):
        """The solved margin through ``x, y`` (display coordinates), hinges at 0 and ``end``."""
        self.margin_src.data = dict(x=x, y=y)
        self.grow_ranges(x, y)
        self.hinge_src.data = dict(x=[0.0, float(end[0])], y=[0.0, float(end[1])])

    def draw_equilibria(self, eqs):
        """Every equilibrium, dashed (green stable, orange unstable)."""
        self.eq_src.data = dict(
            xs=[np.asarray(e.x) for e in eqs],
            ys=[np.asarray(e.y) for e in eqs],
            color=[STABLE if e.stable else UNSTABLE for e in eqs],
        )

    def clear_equilibria(self):
        """Remove the equilibria (they belong to the state they were computed for)."""
        if len(self.eq_src.data["xs"]):
            self.eq_src.data = dict(xs=[], ys=[], color=[])

    # ------------------------------------------------------------------ kappa plot
    def draw_kappa(self, st):
        """kappa of the state ``st``: the curve, and the control points unless the browser
        already shows them (no echo of a drag).  The y range grows, never shrinks."""
        s = np.linspace(0.0, 1.0, 201)
        try:
            kk = st.stiffness()(s)
        except (ValueError, TypeError):
            kk = np.interp(s, st.s, st.kappa)
        self.curve_src.data = dict(s=s, k=kk)
        rng = self.kappa_fig.y_range  # grow (never shrink) to show all of kappa
        lo, hi = float(np.min(kk)) / 1.5, float(np.max(kk)) * 1.5
        if lo < rng.start:
            rng.start = max(lo, KAPPA_MIN)
        if hi > rng.end:
            rng.end = min(hi, KAPPA_MAX)
        pts = dict(s=list(st.s), k=list(st.kappa))
        shown = self.pts_src.data
        if list(shown.get("s", [])) != pts["s"] or list(shown.get("k", [])) != pts["k"]:
            self.pts_src.data = pts  # no echo of a drag the browser already shows

    def draw_envelope(self, env, length=1.0):
        """The fit's envelope on the kappa plot (cleared without one); s in margin lengths."""
        if env is None:
            self.envelope_src.data = dict(
                left=[], right=[], bottom=[], top=[], color=[], identified=[]
            )
            return
        half = env.length / 2
        c = np.asarray(env.s, float) / max(length, 1e-300)
        ok = np.asarray(env.identified, bool)
        self.envelope_src.data = dict(
            left=list(c - half),
            right=list(c + half),
            bottom=list(np.clip(env.lower, KAPPA_MIN, KAPPA_MAX)),
            top=list(np.clip(env.upper, KAPPA_MIN, KAPPA_MAX)),
            color=[STABLE if v else "#999999" for v in ok],
            identified=list(ok),
        )
