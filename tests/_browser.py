"""Drive the designer page in Debian's Chromium with Playwright (tests and the README screenshot).

Playwright's own browser download is not used: the PyPI ``playwright`` package
drives ``/usr/bin/chromium`` (``apt-get install chromium``) via ``executable_path``.
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def chromium_path() -> str | None:
    for p in (
        os.environ.get("WINGOPT_CHROMIUM"),
        "/usr/bin/chromium",
        shutil.which("chromium"),
        shutil.which("chromium-browser"),
    ):
        if p and os.path.isfile(p) and os.access(p, os.X_OK):
            return p
    return None


def skip_reason() -> str | None:
    """Why the browser tests cannot run here (None when they can)."""
    for mod, hint in (
        ("panel", "pip install 'wingopt[design]'"),
        ("playwright", "pip install playwright"),
    ):
        try:
            __import__(mod)
        except ImportError:
            return f"{mod} is not installed ({hint})"
    if chromium_path() is None:
        return "no Chromium installed (apt-get install chromium; .ci/run does it as root)"
    return None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


#: How long a browser test waits for an event (the server up, a solve, a fit) before it fails:
#: generous, since a loaded machine is slow; a test waits on the event itself, never on a clock.
EVENT_TIMEOUT_S = 600.0


@contextmanager
def design_server(*args, timeout: float = EVENT_TIMEOUT_S):
    """Run ``python -m wingopt design ARGS --port P`` and yield ``(url, process)``."""
    port = free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1", MPLBACKEND="Agg")
    proc = subprocess.Popen(
        [sys.executable, "-m", "wingopt", "design", *map(str, args), "--port", str(port)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    url, lines = None, []
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                if proc.poll() is not None:
                    break
                continue
            lines.append(line)
            if "serving at" in line:
                url = line.split("serving at", 1)[1].split()[0]
                break
        if url is None:
            raise RuntimeError("wingopt design did not start:\n" + "".join(lines))
        yield url, proc
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
        if proc.stdout:
            proc.stdout.close()


@contextmanager
def browser_page(width: int = 1400, height: int = 1000):
    """A Playwright page in Debian's Chromium; collects console errors in ``page.errors``."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=chromium_path(), args=CHROMIUM_ARGS, headless=True
        )
        try:
            page = browser.new_page(
                viewport={"width": width, "height": height}, accept_downloads=True
            )
            page.errors = []
            page.on("pageerror", lambda e: page.errors.append(f"pageerror: {e}"))
            page.on(
                "console", lambda m: m.type == "error" and page.errors.append(f"console: {m.text}")
            )
            yield page
        finally:
            browser.close()


_FIND_VIEW = """(name) => {
  const seen = new Set();
  function walk(v) {
    if (!v || seen.has(v)) return null;
    seen.add(v);
    if (v.model && v.model.name === name) return v;
    for (const c of (v.child_views ? [...v.child_views] : [])) { const r = walk(c); if (r) return r; }
    return null;
  }
  for (const r of Bokeh.index.roots) { const f = walk(r); if (f) return f; }
  return null;
}"""

_INSTALL_PROBE = """() => {
  if (window.__wd) return;
  const src = Bokeh.documents[0].get_model_by_name('margin');
  window.__wd = {up: null, changes: [], paints: []};
  document.addEventListener('pointerup', () => { window.__wd.up = performance.now(); }, true);
  document.addEventListener('keydown', (e) => { if (e.key === 'Enter') window.__wd.up = performance.now(); }, true);
  src.properties.data.change.connect(() => {
    window.__wd.changes.push(performance.now());
    requestAnimationFrame(() => window.__wd.paints.push(performance.now()));
  });
}"""


def wait_ready(page, url, timeout_ms: int = int(EVENT_TIMEOUT_S * 1000)):
    page.goto(url)
    page.wait_for_function(
        "() => window.Bokeh && Bokeh.documents.length > 0 && "
        "Bokeh.documents[0].get_model_by_name('margin') && "
        "Bokeh.documents[0].get_model_by_name('margin').data.x.length > 0",
        timeout=timeout_ms,
    )
    page.evaluate(_INSTALL_PROBE)


def source_data(page, name: str) -> dict:
    return page.evaluate(
        "(n) => { const d = Bokeh.documents[0].get_model_by_name(n).data; const o = {};"
        " for (const k of Object.keys(d)) o[k] = Array.from(d[k]); return o; }",
        name,
    )


def point_xy(page, i: int):
    """Page pixel position of control point ``i`` on the kappa plot."""
    return page.evaluate(
        "(i) => { const find = " + _FIND_VIEW + "; const pv = find('kappa-plot');"
        " const d = Bokeh.documents[0].get_model_by_name('kappa-points').data;"
        " const r = pv.canvas_view.el.getBoundingClientRect();"
        " return [r.left + pv.frame.x_scale.compute(d.s[i]),"
        " r.top + pv.frame.y_scale.compute(d.k[i])]; }",
        i,
    )


def _await_redraw(page, n_before: int, timeout_ms: int) -> float:
    page.wait_for_function(
        "(n) => window.__wd.paints.length > n && window.__wd.up !== null",
        arg=n_before,
        timeout=timeout_ms,
    )
    return page.evaluate(
        "(n) => window.__wd.paints[window.__wd.paints.length - 1] - window.__wd.up", n_before
    )


def drag_point(page, i: int, dy: float, timeout_ms: int = int(EVENT_TIMEOUT_S * 1000)) -> float:
    """Drag control point ``i`` by ``dy`` pixels (up is negative); returns the page-side time in
    ms from releasing the mouse to the frame painted after the new margin arrived."""
    x, y = point_xy(page, i)
    n = page.evaluate("() => window.__wd.paints.length")
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x, y + dy / 2, steps=3)
    page.mouse.move(x, y + dy, steps=3)
    page.mouse.up()
    return _await_redraw(page, n, timeout_ms)


def type_kappa(page, text: str):
    box = page.locator(".wingopt-kappa-text input")
    box.fill(text)
    box.press("Enter")


def status_text(page) -> str:
    return page.locator(".wingopt-status-text").inner_text()


def error_text(page) -> str | None:
    """The error shown in the page, or None when no error is visible."""
    loc = page.locator(".wingopt-error-text")
    return loc.first.inner_text() if loc.count() and loc.first.is_visible() else None


def expect_error_containing(page, text: str, timeout_ms: int = int(EVENT_TIMEOUT_S * 1000)):
    """Wait until the page's error pane is visible and holds ``text`` (Playwright's ``expect``
    re-checks on every change of the page), or fail after ``timeout_ms``."""
    from playwright.sync_api import expect

    loc = page.locator(".wingopt-error-text").first
    expect(loc).to_be_visible(timeout=timeout_ms)
    expect(loc).to_contain_text(text, timeout=timeout_ms)


def wait_newest_edit_solved(page, timeout_ms: int = int(EVENT_TIMEOUT_S * 1000)) -> str:
    """Wait until the status line says the newest edit was solved (``edits N, ... solved edit
    N``: Playwright's ``expect`` re-checks the text, inside Panel's shadow roots too, on every
    change); returns the status text."""
    from playwright.sync_api import expect

    expect(page.locator(".wingopt-status-text").first).to_contain_text(
        re.compile(r"edits (\d+)\b[\s\S]*solved edit \1\b"), timeout=timeout_ms
    )
    return status_text(page)


def wait_envelope_shown(page, timeout_ms: int = int(EVENT_TIMEOUT_S * 1000)) -> None:
    """Wait until the kappa plot holds the fit's envelope boxes and the info pane reports what
    they bound (after "fit kappa to the outline")."""
    page.wait_for_function(
        "() => Bokeh.documents[0].get_model_by_name('kappa-envelope').data.left.length > 0",
        timeout=timeout_ms,
    )
    wait_until(page, lambda: "harmonic mean" in info_text(page), timeout_ms, "the envelope report")


def wait_until(page, condition, timeout_ms: int, what: str) -> None:
    """Re-check ``condition()`` (a read of the page, e.g. text inside a shadow root that a
    selector cannot reach) every 200 ms of the page's own clock until it holds; fail after
    ``timeout_ms`` naming ``what``."""
    for _ in range(max(1, timeout_ms // 200)):
        if condition():
            return
        page.wait_for_timeout(200)
    raise AssertionError(f"{what} did not appear within {timeout_ms / 1000:.0f} s")


def info_text(page) -> str:
    """Text of the info pane (fit and equilibria reports), read through its shadow root."""
    loc = page.locator(".wingopt-info")
    if not loc.count():
        return ""
    return loc.first.evaluate("e => (e.shadowRoot || e).textContent || ''")
