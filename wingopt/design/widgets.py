"""The designer's Panel widgets: the sidebar of inputs and the status, error and info panes.

Needs Panel (the optional extra ``pip install 'wingopt[design]'``); imported only when a
page is built.  :class:`Controls` builds the widgets from a
:class:`~wingopt.design.state.DesignState`; the callbacks that connect them to the state
and the solver are the controller's (:class:`~wingopt.design.controller.DesignApp`).
"""

from __future__ import annotations

from functools import partial

import panel as pn

from wingopt.design.state import MAX_POINTS, profile_parameters
from wingopt.model import profiles

__all__ = ["Controls", "POINTS", "LOADED", "kappa_text_of", "mode_options", "mode_value"]

POINTS = "control points (drag)"
LOADED = "loaded / fitted kappa"


def _label(text):
    """A widget's label in the spelling of the installed Panel (1.9 renamed ``name``)."""
    return {"label": text} if "label" in pn.widgets.Widget.param else {"name": text}


def _button(label, color):
    """Button label and colour in the spelling of the installed Panel (1.9 renamed both)."""
    if "color" in pn.widgets.Button.param:
        return {**_label(label), "color": color}
    return {**_label(label), "button_type": color}


def set_label(widget, text):
    """Relabel ``widget`` in the spelling of the installed Panel."""
    if "label" in pn.widgets.Widget.param:
        widget.label = text
    else:
        widget.name = text


def kappa_text_of(st) -> str:
    """The control points' kappa of the state ``st`` as the kappa text box shows it."""
    return ", ".join(f"{v:.4g}" for v in st.kappa)


def mode_options(st) -> list:
    """The kappa menu's entries for the state ``st`` (the loaded kappa only when there is one)."""
    return [POINTS] + ([LOADED] if st.loaded is not None else []) + sorted(profiles.NAMED)


def mode_value(st) -> str:
    """The kappa menu's entry showing the state ``st``'s mode."""
    return {"points": POINTS, "scene": LOADED}.get(st.mode, st.profile)


class Controls:
    """The page's widgets, built to show ``state``; no callbacks are connected here.

    Parameters
    ----------
    state : DesignState
    overlay : wingopt.design.overlay.Overlay or None
        Without one the fit button is disabled (and looks it).
    toml_file, csv_file : callable
        The export buttons' callbacks, each returning a file-like object.
    """

    def __init__(self, state, overlay, toml_file, csv_file):
        st = state
        w = pn.widgets
        self.mode = w.Select(**_label("kappa"), options=mode_options(st), value=mode_value(st))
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
            value=kappa_text_of(st),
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
            **_button("fit kappa to the outline", "primary" if overlay is not None else "light"),
            disabled=overlay is None,
            description=None
            if overlay is not None
            else "start the designer on a wing image or outline to fit kappa",
        )
        self.toml_dl = w.FileDownload(
            callback=toml_file,
            filename="wing.toml",
            **_button("export scene (.toml)", "success"),
        )
        self.csv_dl = w.FileDownload(
            callback=csv_file,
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

    def param_sliders(self, st, on_param):
        """One slider per parameter of ``st``'s profile (none unless in profile mode) in the
        parameter box; a slider's change calls ``on_param(name, event)``."""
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
                s.param.watch(partial(on_param, pname), "value")
                sliders.append(s)
        self.param_box.objects = sliders
