"""The designer's controller: :class:`DesignApp` connects the widgets to the state and the solver.

Needs the optional extra ``pip install 'wingopt[design]'`` (Panel, Bokeh).  The page edits a
:class:`~wingopt.design.state.DesignState`; every change is handed to a
:class:`~wingopt.design.live.CoalescingSolver` and the margin is redrawn when the newest state
is solved.  The figures are :class:`~wingopt.design.plots.Plots`, the widgets
:class:`~wingopt.design.widgets.Controls`.
"""

from __future__ import annotations

import html
import io
import logging
import math
import threading
import time
from functools import partial

import numpy as np
import panel as pn

from wingopt.design.live import LIVE_TOLERANCE, CoalescingSolver, Outcome, display_curve
from wingopt.design.plots import STABLE, UNSTABLE, Plots
from wingopt.design.state import (
    KAPPA_MAX,
    KAPPA_MIN,
    DesignState,
    KappaError,
    parse_kappa_text,
    profile_parameters,
)
from wingopt.design.widgets import (
    LOADED,
    POINTS,
    Controls,
    kappa_text_of,
    mode_options,
    set_label,
)
from wingopt.forward.branches import equilibria
from wingopt.inverse import infer_stiffness
from wingopt.model.stiffness import Stiffness

__all__ = ["DesignApp", "FIT_POINTS"]

log = logging.getLogger(__name__)

FIT_POINTS = 21


def _fmt(v, nd=4):
    return "nan" if v is None or not np.isfinite(v) else f"{v:.{nd}g}"


class DesignApp:
    """One page (one browser session, or one notebook cell).

    Parameters
    ----------
    state : DesignState, optional
    overlay : wingopt.design.overlay.Overlay, optional
        A traced wing shown under the margin; enables the fit button.

    Attributes
    ----------
    plots : Plots
        The margin and kappa figures and their data sources.
    ui : Controls
        The widgets and the status, error and info panes.
    layout : panel.Row
        The page.
    """

    kappa_text_of = staticmethod(kappa_text_of)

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
        self.plots = Plots(overlay)
        self.plots.pts_src.on_change("data", self._on_points_dragged)
        self.ui = Controls(self.state, overlay, self._toml_file, self._csv_file)
        self._connect()
        self._build_params()
        self._sync_load_sliders()
        self._sync_points()
        self.solver = CoalescingSolver(self._on_worker_result)
        ui = self.ui
        self.layout = pn.Row(
            ui.sidebar,
            pn.Column(
                ui.status,
                ui.error,
                ui.info,
                pn.Row(self.plots.margin_pane, self.plots.kappa_pane),
            ),
            sizing_mode="stretch_width",
            name="wingopt-design",
        )
        self._submit()

    @property
    def busy(self) -> bool:
        """Whether an action (all equilibria, the fit) is running."""
        return self._busy.locked()

    # ------------------------------------------------------------------ widgets
    def _connect(self):
        ui = self.ui
        ui.mode.param.watch(self._on_mode, "value")
        ui.scale.param.watch(lambda e: self.edit(scale=float(e.new)), "value")
        ui.npoints.param.watch(self._on_npoints, "value")
        ui.kappa_text.param.watch(self._on_kappa_text, "value")
        ui.control.param.watch(self._on_control, "value")
        ui.force.param.watch(lambda e: self.edit(force=float(e.new)), "value")
        ui.chord.param.watch(lambda e: self.edit(chord=float(e.new)), "value")
        ui.pressure.param.watch(lambda e: self.edit(pressure=float(e.new)), "value")
        ui.start.param.watch(partial(self._on_end, "start"), "value")
        ui.end.param.watch(partial(self._on_end, "end"), "value")
        ui.start_angle.param.watch(lambda e: self.edit(start_angle_deg=float(e.new)), "value")
        ui.end_angle.param.watch(lambda e: self.edit(end_angle_deg=float(e.new)), "value")
        ui.eq_button.on_click(self._on_equilibria)
        ui.fit_button.on_click(self.fit)

    def _on_control(self, event):
        """Switch load control; the newly held quantity starts at its solved value (no jump)."""
        if self._syncing:
            return
        changes = {"control": "chord" if event.new == "chord d" else "force"}
        sh = self.shape
        if sh is not None and sh.success:
            if changes["control"] == "chord":
                chord = self.ui.chord
                changes["chord"] = float(
                    np.clip(round(sh.chord / sh.length, 3), chord.start, chord.end)
                )
        self.edit(**changes)
        self._sync_load_sliders()

    def _sync_load_sliders(self):
        """The slider of the quantity the solve computes is disabled and shows the solved value
        (the chord under load control, F under chord control)."""
        chord, force = self.ui.chord, self.ui.force
        chord_ctl = self.state.control == "chord"
        chord.disabled, force.disabled = not chord_ctl, chord_ctl
        sh = self.shape
        self._syncing = True
        try:
            if sh is not None and np.isfinite(sh.chord) and not chord_ctl:
                chord.value = float(np.clip(sh.chord / sh.length, chord.start, chord.end))
            elif sh is not None and np.isfinite(sh.force) and chord_ctl:
                force.value = float(np.clip(sh.force, force.start, force.end))
        finally:
            self._syncing = False
        for wdg, out, label in (
            (chord, not chord_ctl, "chord d / L"),
            (force, chord_ctl, "F"),
        ):
            set_label(wdg, f"{label} (solved)" if out else label)

    def _build_params(self):
        self.ui.param_sliders(self.state, self._on_param)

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
        error = self.ui.error
        error.object = f"<span class='wingopt-error-text'>{html.escape(msg)}</span>" if msg else ""
        error.visible = bool(msg)

    def edit(self, **changes) -> bool:
        """Apply ``changes`` (:meth:`DesignState.replace` keywords) to the state and solve it.

        An invalid change is refused: the page shows why, the state and widgets stay as they
        were, and the result is False.  Ignored (False) while the page syncs its widgets."""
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
        self.plots.clear_equilibria()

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

    def _set_mode_widget(self, value):
        mode = self.ui.mode
        if mode.value != value or mode.options != mode_options(self.state):
            self._syncing = True
            try:
                mode.options = mode_options(self.state)
                mode.value = value
                self.ui.scale.disabled = value == POINTS
                if value != POINTS:
                    self._build_params()
                else:
                    self.ui.param_box.objects = []
            finally:
                self._syncing = False

    def _on_mode(self, event):
        if self._syncing:
            return
        if event.new == POINTS:
            ok = self.edit(mode="points")
        elif event.new == LOADED:
            ok = self.edit(mode="scene")
            self.ui.param_box.objects = []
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
        self.ui.scale.disabled = self.state.mode == "points"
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
        angle_widget = self.ui.start_angle if which == "start" else self.ui.end_angle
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
        self.edit(**changes)

    def _sync_points(self):
        """Redraw kappa (curve, draggable points, text) from the state, without echoing edits."""
        st = self.state
        ui = self.ui
        self._syncing = True
        try:
            self.plots.draw_kappa(st)
            text = kappa_text_of(st)
            if ui.kappa_text.value != text:
                ui.kappa_text.value = text
            if ui.npoints.value != len(st.s):
                ui.npoints.value = len(st.s)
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
            self.plots.draw_margin(x, y, (sh.x[-1], sh.y[-1]))
            self._sync_load_sliders()
            if out.seq == self.solver.submitted and self.error_message.startswith("solve failed"):
                self._show_error("")
        else:
            self._show_error(f"solve failed: {out.error} (showing the last good shape)")
        if self._sync_due:
            self._sync_points()
        self.redraw_ms.append(1e3 * (time.perf_counter() - out.submitted_at))
        self.ui.status.object = f"<div class='wingopt-status-text'>{self._status_html(out)}</div>"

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
        color = STABLE if sh.stable else UNSTABLE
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
        info = self.ui.info
        if not self._busy.acquire(blocking=False):
            info.object, info.visible = "busy: another action is running", True
            return
        button.disabled = True
        info.object, info.visible = f"{label} ...", True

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
        button.disabled = button is self.ui.fit_button and self.overlay is None
        if isinstance(result, Exception):
            self.ui.info.object = f"**failed:** {type(result).__name__}: {result}"
            return
        result()

    def _on_equilibria(self, _event=None):
        scene = self.state.scene()

        def work():
            eqs = equilibria(scene, segments=200)
            return partial(self._show_equilibria, scene, eqs)

        self._run_in_thread(self.ui.eq_button, work, "equilibria")

    def _show_equilibria(self, scene, eqs):
        self.plots.draw_equilibria(eqs)
        rows = [
            "| # | branch | stable | unstable directions | chord | action |",
            "|---|---|---|---|---|---|",
        ]
        for i, e in enumerate(eqs):
            rows.append(
                f"| {i + 1} | {e.branch} | {e.stable} | {e.unstable_directions} | "
                f"{_fmt(e.chord)} | {_fmt(e.action, 6)} |"
            )
        self.ui.info.object = (
            f"**{len(eqs)} equilibria** (dashed; green stable, orange unstable), "
            "sorted by action:\n\n" + "\n".join(rows)
        )
        self.ui.info.visible = True

    def fit(self, _event=None):
        """Fit kappa to the overlay's margin in a thread (as the fit button does; nothing
        without an overlay); the fitted kappa is loaded when done and the info pane reports
        the fit (:attr:`busy` until then)."""
        if self.overlay is None:
            return
        ov, p = self.overlay, float(self.state.pressure)

        def work():
            est = infer_stiffness(ov.points, pressure=p, min_width=ov.min_width, band="envelope")
            return partial(self._load_fit, est)

        self._run_in_thread(self.ui.fit_button, work, "fit")

    def _load_fit(self, est):
        ui = self.ui
        head = (
            f"**fit:** success = {est.success}, status `{est.status.name}`, rebuild error "
            f"{_fmt(est.rebuild_error, 3)} L. {est.message}"
        )
        k = np.asarray(est.kappa, float)
        if not (np.all(np.isfinite(k)) and np.all(k > 0)):
            ui.info.object = head + "\n\nNo usable kappa: the designer keeps the current one."
            return
        s = np.clip(np.asarray(est.s, float) / float(est.s[-1]), 0.0, 1.0)
        s[0], s[-1] = 0.0, 1.0
        fitted = Stiffness.from_samples(
            s, np.clip(k, KAPPA_MIN, KAPPA_MAX), kind="pchip", name="fitted"
        )
        self._syncing = True
        try:
            ui.control.value, ui.force.value = "force F", 1.0
            ui.start.value = ui.end.value = "pinned"
            ui.start_angle.visible = ui.end_angle.visible = False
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
        ui.scale.value = 1.0
        env = est.envelope
        self.plots.draw_envelope(env, float(est.s[-1]))
        # the report last, once the fit is loaded (a reader of the message sees the new state)
        note = ""
        if env is not None:
            note = (
                f" Shaded: the envelope of every kappa that fits, as bounds on kappa's harmonic mean over "
                f"stretches of {env.length:.2g} L (green: identified, {int(env.identified.sum())} of "
                f"{env.s.size} stretches; grey: undetermined), not pointwise bounds."
            )
        ui.info.object = head + (
            f"\n\nLoaded exactly ({len(s)} samples, F = 1, pinned-pinned); "
            f"dragging one of its {FIT_POINTS} control points edits a copy.{note}"
        )
        self.solver.reset_previous()
        self._submit()

    # ------------------------------------------------------------------ export
    def _toml_file(self):
        return io.BytesIO(self.state.to_toml().encode())

    def _csv_file(self):
        return io.BytesIO(self.state.kappa_csv().encode())

    def close(self):
        """Stop the page's solver thread."""
        self.solver.close()
