"""The interactive kappa designer (``wingopt design``): state, export, coalescing, and the page in
a real headless browser (Debian's Chromium driven by Playwright; skipped where none is installed)."""

from __future__ import annotations

import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import _browser as br
import numpy as np
import pytest

import wingopt
from wingopt import cli
from wingopt.design import (
    CoalescingSolver,
    DesignState,
    KappaError,
    display_curve,
    live_solve,
    load_input,
    load_overlay,
    parse_kappa_text,
)
from wingopt.io.scenes import load_scene
from wingopt.results import Shape

try:
    import panel  # noqa: F401

    HAS_PANEL = True
except ImportError:
    HAS_PANEL = False
needs_panel = pytest.mark.skipif(
    not HAS_PANEL, reason="panel is not installed (pip install 'wingopt[design]')"
)
needs_browser = pytest.mark.skipif(br.skip_reason() is not None, reason=str(br.skip_reason()))


def _shape_distance(a, b) -> float:
    """Largest distance between two margins compared at equal arc length."""
    (ax, ay), (bx, by) = display_curve(a, 401), display_curve(b, 401)
    if len(ax) != len(bx):
        q = np.linspace(0, 1, 401)
        ax, ay = np.interp(q, a.s, a.x), np.interp(q, a.s, a.y)
        bx, by = np.interp(q, b.s, b.x), np.interp(q, b.s, b.y)
    return float(np.max(np.hypot(ax - bx, ay - by)))


def _solve_file(tmp_path, text, name="designed"):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    out = tmp_path / f"out_{name}"
    assert cli.main(["solve", str(path), "--out", str(out), "--quiet"]) == 0
    return Shape.load(out / f"{name}.csv")


def _outline_csv(tmp_path, kappa=None):
    """A traced margin made from a known kappa: the solved wing, rotated, scaled and shifted."""
    scene = wingopt.Scene(stiffness=kappa or wingopt.profiles.fig5_shifted(), force=1.0)
    sh = wingopt.solve(scene, segments=200)
    a = np.radians(25)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    pts = 180.0 * np.c_[sh.x, sh.y] @ R.T + [40.0, 60.0]
    path = tmp_path / "outline.csv"
    path.write_text("x,y\n" + "\n".join(f"{float(x)!r},{float(y)!r}" for x, y in pts))
    return path, sh


# ---------------------------------------------------------------------------- no browser
def test_import_wingopt_does_not_import_panel():
    code = "import sys, wingopt, wingopt.design; print('panel' in sys.modules or 'bokeh' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_design_without_the_extra_says_how_to_install():
    code = (
        "import sys; sys.modules['panel'] = None; sys.modules['bokeh'] = None\n"
        "from wingopt.cli import main; raise SystemExit(main(['design']))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 2
    assert "pip install 'wingopt[design]'" in out.stderr and "Traceback" not in out.stderr


def test_bad_input_file_exits_2(tmp_path, capsys):
    assert cli.main(["design", str(tmp_path / "missing.toml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_non_positive_kappa_is_refused():
    st = DesignState()
    k = np.array(st.kappa)
    for bad in (0.0, -0.01, np.nan):
        k2 = k.copy()
        k2[3] = bad
        with pytest.raises(KappaError):
            st.with_points(st.s, k2)
    with pytest.raises(KappaError, match="> 0"):
        parse_kappa_text("0.1, -0.2, 0.3")
    with pytest.raises(KappaError, match="not a number"):
        parse_kappa_text("0.1, abc")
    # drags are clamped into [0, 1] with fixed ends and sorted, kappa kept in its positive band
    s = np.array(st.s)
    s[0], s[4] = 0.2, 1.7
    moved = st.with_points(s, k * 1e5)
    assert moved.s[0] == 0.0 and moved.s[-1] == 1.0 and np.all(np.diff(moved.s) > 0)
    assert max(moved.kappa) <= 1e2 and min(moved.kappa) > 0


STATES = {
    "points": DesignState(),
    "points, chord control": DesignState(control="chord", chord=0.25),
    "points, pressure, clamped end": DesignState(pressure=0.4, end="clamped", end_angle_deg=-105.0),
    "two_bump with parameters": DesignState(
        mode="profile", profile="two_bump", params=(("c", 2.5), ("shift", 0.7))
    ),
    "step profile, smooth": DesignState(
        mode="profile", profile="step_profile", params=(("smoothness", 0.03),), scale=1.6
    ),  # unscaled (and two_bump at c = 1.6), the margin at F = 1 is a loop: no wing
    "named profile, scaled": DesignState(mode="profile", profile="fig5_shifted", scale=1.2),
}


@pytest.mark.parametrize("name", list(STATES))
def test_export_round_trips_through_wingopt_solve(tmp_path, name):
    st = STATES[name]
    text = st.to_toml()
    path = tmp_path / "x.toml"
    path.write_text(text)
    scene, settings = load_scene(path)
    s = np.linspace(0, 1, 1001)
    np.testing.assert_allclose(scene.stiffness(s), st.stiffness()(s), rtol=1e-12, atol=0)
    assert (scene.start, scene.end, scene.control) == (
        st.scene().start,
        st.scene().end,
        st.scene().control,
    )
    live, method, err = live_solve(st.scene())
    assert err is None, err
    solved = _solve_file(tmp_path, text)
    assert solved.branch == live.branch
    assert _shape_distance(solved, live) < 2e-3  # N = 400 midpoint against the 1e-4 solve


def test_kappa_csv_reads_back(tmp_path):
    st = DesignState().with_points(np.linspace(0, 1, 7), [0.1, 0.05, 0.04, 0.06, 0.08, 0.05, 0.04])
    path = tmp_path / "kappa.csv"
    path.write_text(st.kappa_csv())
    back, overlay = load_input(path)
    assert overlay is None
    np.testing.assert_array_equal(back.s, st.s)
    np.testing.assert_array_equal(back.kappa, st.kappa)
    assert _shape_distance(_solve_file(tmp_path, back.to_toml()), live_solve(st.scene())[0]) < 2e-3


def test_scene_file_loads_into_the_designer(tmp_path):
    scenes = cli.problems_dir() / "scenes"
    st, _ = load_input(scenes / "two_bump_wing.toml")
    scene, _ = load_scene(scenes / "two_bump_wing.toml")
    s = np.linspace(0, 1, 501)
    np.testing.assert_allclose(st.stiffness()(s), scene.stiffness(s), rtol=1e-12)
    assert "gaussian_bumps" in st.to_toml()


def test_coalescing_solves_only_the_latest_state():
    """Edits faster than solves: at most one waits, the newest is solved, nothing queues up."""
    done, lock = [], threading.Lock()

    def slow(state, previous):
        time.sleep(0.02)
        return ("shape", state), "fake", None

    def record(out):
        with lock:
            done.append(out)

    solver = CoalescingSolver(record, solve_state=slow)
    try:
        for i in range(300):
            solver.submit(i)
        assert solver.wait_idle(br.EVENT_TIMEOUT_S)
        assert solver.submitted == 300
        assert solver.solved < 10  # not 300 solves
        assert solver.solved + solver.coalesced == 300
        assert done[-1].state == 299 and done[-1].seq == 300
        assert solver.alive
    finally:
        solver.close()


def test_coalescing_with_real_solves_and_a_bad_state():
    outs = []
    solver = CoalescingSolver(outs.append)
    try:
        st = DesignState()
        k = np.array(st.kappa)
        for i in range(40):
            solver.submit(st.with_points(st.s, k * (1 + 0.01 * i)))
        solver.submit("not a state")  # raises inside the worker
        assert solver.wait_idle(br.EVENT_TIMEOUT_S)
        assert outs[-1].error and not outs[-1].ok and solver.alive
        final = st.with_points(st.s, k * 1.5)
        solver.submit(final)
        assert solver.wait_idle(br.EVENT_TIMEOUT_S)
        assert outs[-1].ok and outs[-1].state is final
        assert solver.solved < solver.submitted
    finally:
        solver.close()


@needs_panel
def test_page_keeps_the_last_good_shape_when_a_solve_fails():
    from wingopt.design.page import DesignApp

    page = DesignApp(DesignState())
    try:
        assert page.solver.wait_idle(br.EVENT_TIMEOUT_S)
        good = dict(page.plots.margin_src.data)
        assert page.shape is not None and page.shape.branch == "wing"
        page.solver._solve_state = lambda state, prev: (None, "failed", "the solver exploded")
        page.edit(force=1.3)
        assert page.solver.wait_idle(br.EVENT_TIMEOUT_S)
        assert page.ui.error.visible and "the solver exploded" in page.error_message
        np.testing.assert_array_equal(page.plots.margin_src.data["x"], good["x"])
        # a refused entry: the state and the text stay as they were
        before = page.state
        page.ui.kappa_text.value = "0.1, " * (len(before.s) - 1) + "-1"
        assert page.state is before and "refused" in page.error_message
        assert page.ui.kappa_text.value == page.kappa_text_of(before)
    finally:
        page.close()


@needs_panel
def test_fit_button_loads_the_inferred_kappa(tmp_path):
    from wingopt.design.page import DesignApp

    path, truth = _outline_csv(tmp_path)
    ov = load_overlay(path)
    assert (
        np.max(np.abs(ov.margin[0])) < 1e-12 and abs(ov.margin[-1, 1]) < 1e-12
    )  # hinges on the chord
    assert np.max(np.abs(ov.margin[-1] - [truth.x[-1], truth.y[-1]])) < 1e-4  # length unit L
    page = DesignApp(DesignState(), overlay=ov)
    try:
        page.fit()
        deadline = time.monotonic() + br.EVENT_TIMEOUT_S  # a failure bound, not a timing claim
        while time.monotonic() < deadline and (page.busy or "fit:" not in page.ui.info.object):
            time.sleep(0.05)
        assert "success = True" in page.ui.info.object, page.ui.info.object
        assert len(page.state.s) == 21 and page.state.mode == "scene"  # the fit, loaded exactly
        assert page.solver.wait_idle(br.EVENT_TIMEOUT_S)
        assert _shape_distance(page.shape, truth) < 0.02
        # the fit's envelope on the kappa plot: one box per stretch tiling [0, 1], and the loaded
        # kappa's harmonic mean over each stretch inside its box
        from wingopt.inverse.envelope import harmonic_mean

        env = page.plots.envelope_src.data
        n = len(env["left"])
        assert n == 10 and "envelope" in page.ui.info.object
        assert np.allclose(env["left"], np.arange(n) / n) and np.allclose(
            env["right"], np.arange(1, n + 1) / n
        )
        assert all(b <= q for b, q in zip(env["bottom"], env["top"]))
        s = np.linspace(0, 1, 801)
        K = harmonic_mean(s, page.state.stiffness()(s), (np.arange(n) + 0.5) / n, 1.0 / n)
        assert np.all(K >= np.array(env["bottom"]) * 0.97) and np.all(
            K <= np.array(env["top"]) * 1.03
        )
        assert sum(env["identified"]) >= 5  # a model-made outline: mostly identified
    finally:
        page.close()


@needs_panel
def test_notebook_app_builds():
    import panel as pn

    layout = wingopt.design.app(wingopt.Scene(stiffness=wingopt.profiles.two_bump(), force=1.0))
    assert isinstance(layout, pn.layout.Panel)
    root = layout.get_root()
    assert root is not None


# ---------------------------------------------------------------------------- real browser
@needs_browser
def test_browser_drag_redraws_the_margin(tmp_path):
    outline, _ = _outline_csv(tmp_path)
    with br.design_server(outline) as (url, proc), br.browser_page() as page:
        br.wait_ready(page, url)
        assert "wing" in br.status_text(page)
        latencies = []
        for i, dy in ((5, -40), (3, 30), (8, -25), (5, 20), (2, -15), (7, 25)):
            before = br.source_data(page, "margin")
            latencies.append(br.drag_point(page, i, dy))
            after = br.source_data(page, "margin")
            assert np.max(np.abs(np.array(after["y"]) - np.array(before["y"]))) > 1e-4
            assert br.error_text(page) is None, br.error_text(page)
        page.screenshot(path=str(tmp_path / "design.png"))
        assert (tmp_path / "design.png").stat().st_size > 10000
        print(
            f"edit-to-redraw in the page (ms): {[round(t, 1) for t in latencies]}, "
            f"median {statistics.median(latencies):.1f}"
        )
        # no bound on the latency here: a timed assertion races a loaded machine (the README's
        # figure is measured, and the redraw itself is checked above)

        # a non-positive kappa typed into the page is refused, the margin stays
        n = len(br.source_data(page, "kappa-points")["k"])
        before = br.source_data(page, "margin")
        br.type_kappa(page, ", ".join(["0.05"] * (n - 1) + ["-0.1"]))
        br.expect_error_containing(page, "refused")
        assert br.source_data(page, "margin") == before

        # many quick edits: the server coalesces them, stays up and ends on the newest state
        for k in range(25):
            br.type_kappa(page, ", ".join([f"{0.04 + 0.001 * k:.4f}"] * n))
        status = br.wait_newest_edit_solved(page)
        edits = int(status.split("edits ")[1].split(",")[0])
        assert edits >= 25 and f"solved edit {edits}" in status
        assert proc.poll() is None
        assert not [e for e in page.errors if "favicon" not in e], page.errors


@needs_browser
def test_browser_export_round_trips_through_wingopt_solve(tmp_path):
    with br.design_server() as (url, proc), br.browser_page() as page:
        br.wait_ready(page, url)
        br.drag_point(page, 4, -30)
        page.wait_for_timeout(300)
        with page.expect_download(timeout=20000) as dl:
            page.get_by_text("export scene (.toml)").click()
        toml_path = tmp_path / "wing.toml"
        dl.value.save_as(toml_path)
        with page.expect_download(timeout=20000) as dl:
            page.get_by_text("export kappa (.csv)").click()
        csv_path = tmp_path / "kappa.csv"
        dl.value.save_as(csv_path)
        shown = br.source_data(page, "margin")
        pts = br.source_data(page, "kappa-points")
    scene, _ = load_scene(toml_path)
    np.testing.assert_allclose(scene.stiffness(np.array(pts["s"])), pts["k"], rtol=1e-12)
    solved = _solve_file(tmp_path, toml_path.read_text(), "wing")
    # the page's margin (accuracy-driven solve, drawn as a spline) against wingopt solve at N = 400
    q = np.linspace(0, 1, len(shown["x"]))
    d = np.hypot(
        np.interp(q, solved.s, solved.x) - shown["x"], np.interp(q, solved.s, solved.y) - shown["y"]
    )
    assert d.max() < 2e-3
    back, _ = load_input(csv_path)
    np.testing.assert_allclose(back.kappa, pts["k"], rtol=1e-12)


@needs_browser
def test_browser_fit_shows_the_envelope():
    """After "fit" on the shipped mosquito image the kappa plot holds the fit's envelope: a box per
    stretch, identified ones green, and the report says what it bounds."""
    image = Path(__file__).resolve().parent / "data" / "wings" / "mosquito_balrog_ae_aegypti_01.png"
    with br.design_server(image) as (url, _proc), br.browser_page(1280, 800) as page:
        br.wait_ready(page, url)
        assert br.source_data(page, "kappa-envelope")["left"] == []
        page.get_by_text("fit kappa to the outline").click()
        br.wait_envelope_shown(page)
        env = br.source_data(page, "kappa-envelope")
        assert len(env["left"]) == 10 and all(b <= t for b, t in zip(env["bottom"], env["top"]))
        assert set(env["color"]) <= {"#1b9e77", "#999999"} and any(env["identified"])
        assert [c == "#1b9e77" for c in env["color"]] == list(env["identified"])
        assert "harmonic mean" in br.info_text(page)


@needs_browser
def test_browser_page_fits_is_to_scale_and_refuses_quietly(tmp_path):
    """At 1280 x 800 both plots show; over an image the margin plot is to scale; a refused
    entry logs one line (no traceback); without an outline the fit button is not primary;
    under load control the chord slider is disabled and shows the solved chord."""
    image = Path(__file__).resolve().parent / "data" / "wings" / "mosquito_balrog_ae_aegypti_01.png"
    with br.design_server(image) as (url, proc), br.browser_page(1280, 800) as page:
        br.wait_ready(page, url)
        boxes = [page.locator(".bk-Figure").nth(i).bounding_box() for i in range(2)]
        assert all(b["x"] + b["width"] <= 1280 and b["y"] + b["height"] <= 800 for b in boxes), (
            boxes
        )
        r = page.evaluate(
            "() => { const p = Bokeh.documents[0].get_model_by_name('margin-plot'); return "
            "[p.x_range.start, p.x_range.end, p.y_range.start, p.y_range.end, p.inner_width, "
            "p.inner_height]; }"
        )
        assert (r[1] - r[0]) / r[4] == pytest.approx((r[3] - r[2]) / r[5], rel=0.01)
        n = len(br.source_data(page, "kappa-points")["k"])
        before = br.source_data(page, "margin")
        br.type_kappa(page, "abc")
        br.expect_error_containing(page, "abc")
        br.type_kappa(page, ", ".join(["0.05"] * (n - 1) + ["-0.1"]))
        br.expect_error_containing(page, "-0.1")  # the page's own update, however long it takes
        assert "refused" in br.error_text(page) and br.source_data(page, "margin") == before
        status = br.status_text(page)
        solved = float(status.split("chord = ")[1].split(",")[0])
        label = page.get_by_text("chord d / L (solved)").first.evaluate(
            "e => e.closest('.bk-input-group, .bk-slider-title, div').innerText"
        )
        shown = float(label.split(":")[-1])
        assert shown == pytest.approx(solved, abs=6e-4), (label, status)
        proc.terminate()  # the server logs a refusal before the page shows it (unbuffered)
        out = proc.stdout.read()
    lines = [ln for ln in out.splitlines() if ln.strip() and "serving at" not in ln]
    # one refusal per edit (a browser may deliver the same edit twice: the same line again)
    assert len(set(lines)) == 2 and all("refused" in ln for ln in lines), out[:3000]
    assert "abc" in lines[0] and "-0.1" in lines[-1]
    assert "Traceback" not in out
    assert 0 < solved < 0.2
    with br.design_server() as (url, _proc), br.browser_page(1280, 800) as page:
        br.wait_ready(page, url)
        cls = page.get_by_text("fit kappa to the outline").evaluate(
            "e => e.closest('button').className"
        )
        assert "bk-btn-primary" not in cls and "bk-btn-light" in cls
