"""The designer page: Panel widgets around two Bokeh figures.

Needs the optional extra ``pip install 'wingopt[design]'`` (Panel, Bokeh).  The
page edits a :class:`~wingopt.design.state.DesignState`; every change is
handed to a :class:`~wingopt.design.live.CoalescingSolver` and the margin is
redrawn when the newest state is solved.  All plotting is Bokeh; there is no
hand-written JavaScript.
"""

from __future__ import annotations

import html
import io
import logging
import math
import socket
import threading
import time
import webbrowser
from functools import partial

import numpy as np
import panel as pn
from bokeh.models import BoxZoomTool, ColumnDataSource, PointDrawTool
from bokeh.plotting import figure

from wingopt.design.live import LIVE_TOLERANCE, CoalescingSolver, Outcome, display_curve
from wingopt.design.overlay import load_overlay
from wingopt.design.state import (
    KAPPA_MAX,
    KAPPA_MIN,
    MAX_POINTS,
    DesignState,
    KappaError,
    parse_kappa_text,
    profile_parameters,
)
from wingopt.forward.branches import equilibria
from wingopt.inverse import infer_stiffness
from wingopt.model import profiles
from wingopt.model.stiffness import Stiffness

__all__ = ["DesignApp", "app", "serve"]

log = logging.getLogger(__name__)

POINTS = "control points (drag)"
LOADED = "loaded / fitted kappa"
FIT_POINTS = 21
_STABLE, _UNSTABLE = "#1b9e77", "#d95f02"
# plot frames in screen pixels: the page fits a 1280 x 800 window (sidebar 300 px)
MARGIN_FRAME = (470, 400)
KAPPA_FRAME = (300, 400)


def _label(text):
    """A widget's label in the spelling of the installed Panel (1.9 renamed ``name``)."""
    return {"label": text} if "label" in pn.widgets.Widget.param else {"name": text}


def _button(label, color):
    """Button label and colour in the spelling of the installed Panel (1.9 renamed both)."""
    if "color" in pn.widgets.Button.param:
        return {**_label(label), "color": color}
    return {**_label(label), "button_type": color}


def _fmt(v, nd=4):
    return "nan" if v is None or not np.isfinite(v) else f"{v:.{nd}g}"


class DesignApp:
    """One page (one browser session, or one notebook cell).

    Parameters
    ----------
    state : DesignState, optional
    overlay : wingopt.design.overlay.Overlay, optional
        A traced wing shown under the margin; enables the fit button.
    """

    def __init__(self, state: DesignState | None = None, overlay=None):
        self.state = state or DesignState()
        self.overlay = overlay
        self.shape = None  # last good shape
        self.last_outcome = None
        self.redraw_ms = []  # server-side edit-to-redraw times
        self._syncing = False
        self.error_message = ""
        self._sync_due = False
        self._busy = threading.Lock()
        self._doc = pn.state.curdoc
        self._build_figures()
        self._build_widgets()
        self._sync_points()
        self.solver = CoalescingSolver(self._on_worker_result)
        self.layout = pn.Row(
            self.sidebar,
            pn.Column(
                self.status, self.error, self.info, pn.Row(self.margin_pane, self.kappa_pane)
            ),
            sizing_mode="stretch_width",
            name="wingopt-design",
        )
        self._submit()

    # ------------------------------------------------------------------ figures
    def _build_figures(self):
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
            **({"legend_label": "traced margin"} if self.overlay is not None else {}),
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
        self._set_ranges(-0.45, 0.75, -0.12, 0.75)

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
        self.pts_src.on_change("data", self._on_points_dragged)
        self.kappa_fig = k
        self.margin_pane = pn.pane.Bokeh(m)
        self.kappa_pane = pn.pane.Bokeh(k)
        self._draw_overlay()

    def _draw_overlay(self):
        ov = self.overlay
        if ov is None:
            return
        self.trace_src.data = dict(x=ov.margin[:, 0], y=ov.margin[:, 1])
        if ov.outline is not None:
            self.outline_src.data = dict(x=ov.outline[:, 0], y=ov.outline[:, 1])
        x0, y0, w, h = ov.extent
        if ov.image is not None:
            self.image_src.data = dict(image=[ov.image], x=[x0], y=[y0], dw=[w], dh=[h])
        self._set_ranges(x0, x0 + w, y0, y0 + h)

    def _set_ranges(self, x0, x1, y0, y1):
        """Show at least [x0, x1] x [y0, y1] to scale: one data unit is as many pixels in x as
        in y (the shorter side is widened about its centre)."""
        fw, fh = MARGIN_FRAME
        per_px = max((x1 - x0) / fw, (y1 - y0) / fh)
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        xr, yr = self.margin_fig.x_range, self.margin_fig.y_range
        xr.start, xr.end = cx - 0.5 * per_px * fw, cx + 0.5 * per_px * fw
        yr.start, yr.end = cy - 0.5 * per_px * fh, cy + 0.5 * per_px * fh

    # ------------------------------------------------------------------ widgets
    def _build_widgets(self):
        st = self.state
        w = pn.widgets
        self.mode = w.Select(
            **_label("kappa"), options=self._mode_options(st), value=self._mode_value(st)
        )
        self.param_box = pn.Column()
        self.scale = w.FloatSlider(
            **_label("stiffness factor (profile)"),
            start=0.2,
            end=5.0,
            step=0.01,
            value=st.scale,
            disabled=st.mode == "points",
        )
        self.npoints = w.IntInput(
            **_label("control points"), value=len(st.s), start=3, end=MAX_POINTS
        )
        self.kappa_text = w.TextInput(
            **_label("kappa at the control points (> 0)"),
            value=self._kappa_text(st),
            css_classes=["wingopt-kappa-text"],
        )
        self.control = w.RadioButtonGroup(
            **_label("load"),
            options=["force F", "chord d"],
            value="chord d" if st.control == "chord" else "force F",
        )
        self.force = w.FloatSlider(**_label("F"), start=0.1, end=5.0, step=0.01, value=st.force)
        self.chord = w.FloatSlider(
            **_label("chord d / L"),
            start=-0.9,
            end=0.95,
            step=0.001,
            value=st.chord,
            format="0.000",
        )
        self.pressure = w.FloatSlider(
            **_label("pressure p L / F"), start=-2.0, end=2.0, step=0.01, value=st.pressure
        )
        self.start = w.Select(
            **_label("start (anterior) end"), options=["pinned", "clamped"], value=st.start
        )
        self.end = w.Select(
            **_label("end (posterior) end"), options=["pinned", "clamped"], value=st.end
        )
        self.start_angle = w.FloatSlider(
            **_label("start angle (deg)"),
            start=-180,
            end=180,
            step=0.5,
            value=st.start_angle_deg,
            visible=st.start == "clamped",
        )
        self.end_angle = w.FloatSlider(
            **_label("end angle (deg)"),
            start=-180,
            end=180,
            step=0.5,
            value=st.end_angle_deg,
            visible=st.end == "clamped",
        )
        self.eq_button = w.Button(**_button("all equilibria", "default"))
        # without an outline the fit button is disabled, and looks it (light, not primary)
        self.fit_button = w.Button(
            **_button(
                "fit kappa to the outline", "primary" if self.overlay is not None else "light"
            ),
            disabled=self.overlay is None,
            description=None
            if self.overlay is not None
            else "start the designer on a wing image or outline to fit kappa",
        )
        self.toml_dl = w.FileDownload(
            callback=self._toml_file,
            filename="wing.toml",
            **_button("export scene (.toml)", "success"),
        )
        self.csv_dl = w.FileDownload(
            callback=self._csv_file,
            filename="kappa.csv",
            **_button("export kappa (.csv)", "success"),
        )
        self.status = pn.pane.HTML(
            "solving ...",
            name="status",
            css_classes=["wingopt-status"],
            sizing_mode="stretch_width",
        )
        self.error = pn.pane.Alert(
            "", alert_type="danger", visible=False, name="error", css_classes=["wingopt-error"]
        )
        self.info = pn.pane.Markdown(
            "", visible=False, css_classes=["wingopt-info"], sizing_mode="stretch_width"
        )
        self.mode.param.watch(self._on_mode, "value")
        self.scale.param.watch(lambda e: self._edit(scale=float(e.new)), "value")
        self.npoints.param.watch(self._on_npoints, "value")
        self.kappa_text.param.watch(self._on_kappa_text, "value")
        self.control.param.watch(self._on_control, "value")
        self.force.param.watch(lambda e: self._edit(force=float(e.new)), "value")
        self.chord.param.watch(lambda e: self._edit(chord=float(e.new)), "value")
        self.pressure.param.watch(lambda e: self._edit(pressure=float(e.new)), "value")
        self.start.param.watch(partial(self._on_end, "start"), "value")
        self.end.param.watch(partial(self._on_end, "end"), "value")
        self.start_angle.param.watch(lambda e: self._edit(start_angle_deg=float(e.new)), "value")
        self.end_angle.param.watch(lambda e: self._edit(end_angle_deg=float(e.new)), "value")
        self.eq_button.on_click(self._on_equilibria)
        self.fit_button.on_click(self._on_fit)
        self._build_params()
        self.sidebar = pn.Column(
            "## wingopt design",
            self.mode,
            self.param_box,
            self.scale,
            self.npoints,
            self.kappa_text,
            "### loads",
            self.control,
            self.force,
            self.chord,
            self.pressure,
            "### ends",
            self.start,
            self.start_angle,
            self.end,
            self.end_angle,
            "### actions",
            self.eq_button,
            self.fit_button,
            self.toml_dl,
            self.csv_dl,
            width=300,
        )
        self._sync_load_sliders()

    def _on_control(self, event):
        """Switch load control; the newly held quantity starts at its solved value (no jump)."""
        if self._syncing:
            return
        changes = {"control": "chord" if event.new == "chord d" else "force"}
        sh = self.shape
        if sh is not None and sh.success:
            if changes["control"] == "chord":
                changes["chord"] = float(
                    np.clip(round(sh.chord / sh.length, 3), self.chord.start, self.chord.end)
                )
        self._edit(**changes)
        self._sync_load_sliders()

    def _sync_load_sliders(self):
        """The slider of the quantity the solve computes is disabled and shows the solved value
        (the chord under load control, F under chord control)."""
        chord_ctl = self.state.control == "chord"
        self.chord.disabled, self.force.disabled = not chord_ctl, chord_ctl
        sh = self.shape
        self._syncing = True
        try:
            if sh is not None and np.isfinite(sh.chord) and not chord_ctl:
                self.chord.value = float(
                    np.clip(sh.chord / sh.length, self.chord.start, self.chord.end)
                )
            elif sh is not None and np.isfinite(sh.force) and chord_ctl:
                self.force.value = float(np.clip(sh.force, self.force.start, self.force.end))
        finally:
            self._syncing = False
        for wdg, out, label in (
            (self.chord, not chord_ctl, "chord d / L"),
            (self.force, chord_ctl, "F"),
        ):
            text = f"{label} (solved)" if out else label
            if "label" in pn.widgets.Widget.param:
                wdg.label = text
            else:
                wdg.name = text

    def _build_params(self):
        st = self.state
        sliders = []
        if st.mode == "profile":
            given = dict(st.params)
            for pname, (lo, hi, default) in profile_parameters(st.profile).items():
                s = pn.widgets.FloatSlider(
                    **_label(pname),
                    start=lo,
                    end=hi,
                    step=(hi - lo) / 200,
                    value=float(given.get(pname, default)),
                )
                s.param.watch(partial(self._on_param, pname), "value")
                sliders.append(s)
        self.param_box.objects = sliders

    @staticmethod
    def _kappa_text(st):
        return ", ".join(f"{v:.4g}" for v in st.kappa)

    # ------------------------------------------------------------------ edits
    def _refuse(self, exc):
        """A refused entry: the banner in the page, one log line, the widgets back to the state.

        The widgets are reset on the next tick, under the document lock: Panel runs widget
        callbacks outside it, and changing a Bokeh source there raises (a long traceback per
        refused entry)."""
        msg = f"refused: {exc}"
        log.warning("wingopt design: %s", msg)
        self._show_error(msg)
        self._schedule(self._sync_points)

    def _show_error(self, msg):
        self.error_message = msg
        self.error.object = (
            f"<span class='wingopt-error-text'>{html.escape(msg)}</span>" if msg else ""
        )
        self.error.visible = bool(msg)

    def _edit(self, **changes):
        """Apply changes to the state (refused with a message when invalid) and solve."""
        if self._syncing:
            return False
        try:
            new = self.state.replace(**changes)
            new.scene()
        except (KappaError, ValueError, TypeError) as exc:
            self._refuse(exc)
            return False
        self.state = new
        self._show_error("")
        self._submit()
        return True

    def _submit(self):
        """Hand the state to the solver first; the kappa plot and text follow the new margin."""
        self.solver.submit(self.state)
        self._sync_due = True
        if len(self.eq_src.data["xs"]):
            self.eq_src.data = dict(xs=[], ys=[], color=[])

    def _on_points_dragged(self, attr, old, new):
        if self._syncing:
            return
        s, k = np.asarray(new.get("s", []), float), np.asarray(new.get("k", []), float)
        try:
            state = self.state.with_points(s, k)
        except (KappaError, ValueError) as exc:
            self._refuse(exc)
            return
        self.state = state
        self._show_error("")
        self._set_mode_widget(POINTS)
        self._submit()

    def _on_kappa_text(self, event):
        if self._syncing:
            return
        try:
            k = parse_kappa_text(event.new, len(self.state.s))
            if np.any(k < KAPPA_MIN) or np.any(k > KAPPA_MAX):
                raise KappaError(f"kappa must lie in [{KAPPA_MIN:g}, {KAPPA_MAX:g}]")
            state = self.state.with_points(self.state.s, k)
        except (KappaError, ValueError) as exc:
            self._refuse(exc)
            return
        self.state = state
        self._show_error("")
        self._set_mode_widget(POINTS)
        self._submit()

    @staticmethod
    def _mode_options(st):
        return [POINTS] + ([LOADED] if st.loaded is not None else []) + sorted(profiles.NAMED)

    @staticmethod
    def _mode_value(st):
        return {"points": POINTS, "scene": LOADED}.get(st.mode, st.profile)

    def _set_mode_widget(self, value):
        if self.mode.value != value or self.mode.options != self._mode_options(self.state):
            self._syncing = True
            try:
                self.mode.options = self._mode_options(self.state)
                self.mode.value = value
                self.scale.disabled = value == POINTS
                self._build_params() if value != POINTS else setattr(self.param_box, "objects", [])
            finally:
                self._syncing = False

    def _on_mode(self, event):
        if self._syncing:
            return
        if event.new == POINTS:
            ok = self._edit(mode="points")
        elif event.new == LOADED:
            ok = self._edit(mode="scene")
            self.param_box.objects = []
        else:
            params = tuple((p, v[2]) for p, v in profile_parameters(event.new).items())
            try:
                new = self.state.replace(mode="profile", profile=event.new, params=params)
                new = new.resampled(len(new.s))
            except (KappaError, ValueError) as exc:
                self._refuse(exc)
                return
            self.state = new
            self._build_params()
            self._show_error("")
            self._submit()
            ok = True
        self.scale.disabled = self.state.mode == "points"
        return ok

    def _on_param(self, pname, event):
        params = dict(self.state.params)
        params[pname] = float(event.new)
        try:
            new = self.state.replace(params=tuple(params.items())).resampled(len(self.state.s))
        except (KappaError, ValueError) as exc:
            self._refuse(exc)
            return
        self.state = new
        self._show_error("")
        self._submit()

    def _on_npoints(self, event):
        try:
            new = self.state.resampled(int(event.new))
        except (KappaError, ValueError) as exc:
            self._refuse(exc)
            return
        self.state = new
        self._schedule(self._sync_points)
        if new.mode == "points":
            self._submit()

    def _on_end(self, which, event):
        changes = {which: event.new}
        angle_widget = self.start_angle if which == "start" else self.end_angle
        angle_widget.visible = event.new == "clamped"
        if event.new == "clamped" and self.shape is not None:  # clamp at the current angle
            phi = self.shape.phi[0 if which == "start" else -1]
            deg = float(np.clip(math.degrees(phi), -180, 180))
            changes[f"{which}_angle_deg"] = deg
            self._syncing = True
            try:
                angle_widget.value = round(deg, 1)
            finally:
                self._syncing = False
        self._edit(**changes)

    def _sync_points(self):
        """Redraw kappa (curve, draggable points, text) from the state, without echoing edits."""
        st = self.state
        self._syncing = True
        try:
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
            text = self._kappa_text(st)
            if self.kappa_text.value != text:
                self.kappa_text.value = text
            if self.npoints.value != len(st.s):
                self.npoints.value = len(st.s)
            self._sync_due = False
        finally:
            self._syncing = False

    # ------------------------------------------------------------------ results
    def _schedule(self, fn):
        doc = self._doc
        if doc is not None and getattr(doc, "session_context", None) is not None:
            doc.add_next_tick_callback(fn)
        else:
            fn()

    def _on_worker_result(self, out: Outcome):
        self._schedule(partial(self._apply, out))

    def _apply(self, out: Outcome):
        self.last_outcome = out
        if out.ok:
            sh = out.shape
            self.shape = sh
            x, y = display_curve(sh)
            self.margin_src.data = dict(x=x, y=y)
            self._grow_ranges(x, y)
            self.hinge_src.data = dict(x=[0.0, float(sh.x[-1])], y=[0.0, float(sh.y[-1])])
            self._sync_load_sliders()
            if out.seq == self.solver.submitted and self.error_message.startswith("solve failed"):
                self._show_error("")
        else:
            self._show_error(f"solve failed: {out.error} (showing the last good shape)")
        if self._sync_due:
            self._sync_points()
        self.redraw_ms.append(1e3 * (time.perf_counter() - out.submitted_at))
        self.status.object = f"<div class='wingopt-status-text'>{self._status_html(out)}</div>"

    def _grow_ranges(self, x, y):
        """Widen the margin plot's ranges (never shrink them) so the whole margin shows, to scale."""
        pad = 0.05
        xr, yr = self.margin_fig.x_range, self.margin_fig.y_range
        x0, x1 = min(xr.start, float(np.min(x)) - pad), max(xr.end, float(np.max(x)) + pad)
        y0, y1 = min(yr.start, float(np.min(y)) - pad), max(yr.end, float(np.max(y)) + pad)
        if (x0, x1, y0, y1) != (xr.start, xr.end, yr.start, yr.end):
            self._set_ranges(x0, x1, y0, y1)

    def _status_html(self, out: Outcome) -> str:
        sh = self.shape
        solver = self.solver
        counts = f"edits {solver.submitted}, solves {solver.solved}, coalesced {solver.coalesced}"
        timing = (
            f"solve {1e3 * out.wall_time:.1f} ms ({out.method}), "
            f"edit to redraw {self.redraw_ms[-1]:.1f} ms"
        )
        if sh is None:
            return f"<b>no shape yet</b> | {timing} | {counts}"
        stable = {True: "stable", False: "unstable", None: "stability not classified"}[sh.stable]
        color = _STABLE if sh.stable else _UNSTABLE
        return (
            f"<span class='wingopt-branch' style='color:{color}'><b>{sh.branch}, {stable}</b></span>"
            f" | status <code>{sh.status.name}</code> | F = {_fmt(sh.force)}, chord = "
            f"{_fmt(sh.chord)}, area = {_fmt(sh.area)}, N = {sh.segments}, error estimate "
            f"{_fmt(sh.error_estimate, 2)} (target {LIVE_TOLERANCE:g})<br>"
            f"<small>{html.escape(sh.message)}</small><br><small>{timing} | {counts} | "
            f"<span class='wingopt-seq'>solved edit {out.seq}</span></small>"
        )

    # ------------------------------------------------------------------ actions
    def _run_in_thread(self, button, work, label):
        if not self._busy.acquire(blocking=False):
            self.info.object, self.info.visible = "busy: another action is running", True
            return
        button.disabled = True
        self.info.object, self.info.visible = f"{label} ...", True

        def run():
            try:
                result = work()
            except Exception as exc:
                result = exc
            finally:
                self._busy.release()
            self._schedule(partial(self._finish_action, button, result))

        threading.Thread(target=run, daemon=True, name=f"wingopt-design-{label}").start()

    def _finish_action(self, button, result):
        button.disabled = button is self.fit_button and self.overlay is None
        if isinstance(result, Exception):
            self.info.object = f"**failed:** {type(result).__name__}: {result}"
            return
        result()

    def _on_equilibria(self, _event=None):
        scene = self.state.scene()

        def work():
            eqs = equilibria(scene, segments=200)
            return partial(self._show_equilibria, scene, eqs)

        self._run_in_thread(self.eq_button, work, "equilibria")

    def _show_equilibria(self, scene, eqs):
        self.eq_src.data = dict(
            xs=[np.asarray(e.x) for e in eqs],
            ys=[np.asarray(e.y) for e in eqs],
            color=[_STABLE if e.stable else _UNSTABLE for e in eqs],
        )
        rows = [
            "| # | branch | stable | unstable directions | chord | action |",
            "|---|---|---|---|---|---|",
        ]
        for i, e in enumerate(eqs):
            rows.append(
                f"| {i + 1} | {e.branch} | {e.stable} | {e.unstable_directions} | "
                f"{_fmt(e.chord)} | {_fmt(e.action, 6)} |"
            )
        self.info.object = (
            f"**{len(eqs)} equilibria** (dashed; green stable, orange unstable), "
            "sorted by action:\n\n" + "\n".join(rows)
        )
        self.info.visible = True

    def _on_fit(self, _event=None):
        if self.overlay is None:
            return
        ov, p = self.overlay, float(self.state.pressure)

        def work():
            est = infer_stiffness(ov.points, pressure=p, min_width=ov.min_width, band="envelope")
            return partial(self._load_fit, est)

        self._run_in_thread(self.fit_button, work, "fit")

    def _load_fit(self, est):
        head = (
            f"**fit:** success = {est.success}, status `{est.status.name}`, rebuild error "
            f"{_fmt(est.rebuild_error, 3)} L. {est.message}"
        )
        k = np.asarray(est.kappa, float)
        if not (np.all(np.isfinite(k)) and np.all(k > 0)):
            self.info.object = head + "\n\nNo usable kappa: the designer keeps the current one."
            return
        s = np.clip(np.asarray(est.s, float) / float(est.s[-1]), 0.0, 1.0)
        s[0], s[-1] = 0.0, 1.0
        fitted = Stiffness.from_samples(
            s, np.clip(k, KAPPA_MIN, KAPPA_MAX), kind="pchip", name="fitted"
        )
        self._syncing = True
        try:
            self.control.value, self.force.value = "force F", 1.0
            self.start.value = self.end.value = "pinned"
            self.start_angle.visible = self.end_angle.visible = False
        finally:
            self._syncing = False
        try:
            self.state = self.state.replace(
                control="force",
                force=1.0,
                start="pinned",
                end="pinned",
                pressure=float(est.pressure),
                mode="scene",
                loaded=fitted,
                scale=1.0,
            ).resampled(FIT_POINTS)
        except (KappaError, ValueError) as exc:
            self._refuse(exc)
            return
        self._set_mode_widget(LOADED)
        self.scale.value = 1.0
        env = est.info.get("envelope") if est.band_kind == "envelope" else None
        self._draw_envelope(env, float(est.s[-1]))
        # the report last, once the fit is loaded (a reader of the message sees the new state)
        note = ""
        if env is not None:
            note = (
                f" Shaded: the envelope of every kappa that fits, as bounds on kappa's harmonic mean over "
                f"stretches of {env.length:.2g} L (green: identified, {int(env.identified.sum())} of "
                f"{env.s.size} stretches; grey: undetermined), not pointwise bounds."
            )
        self.info.object = head + (
            f"\n\nLoaded exactly ({len(s)} samples, F = 1, pinned-pinned); "
            f"dragging one of its {FIT_POINTS} control points edits a copy.{note}"
        )
        self.solver.reset_previous()
        self._submit()

    def _draw_envelope(self, env, length=1.0):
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
            color=[_STABLE if v else "#999999" for v in ok],
            identified=list(ok),
        )

    # ------------------------------------------------------------------ export
    def _toml_file(self):
        return io.BytesIO(self.state.to_toml().encode())

    def _csv_file(self):
        return io.BytesIO(self.state.kappa_csv().encode())

    def close(self):
        self.solver.close()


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
