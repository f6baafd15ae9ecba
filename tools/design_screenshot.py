"""The README's designer screenshot and its edit-to-redraw numbers, in headless Chromium.

    .venv/bin/python tools/design_screenshot.py [IMAGE] [--out docs/figures/design]

Starts ``wingopt design IMAGE``, drags control points (recording, in the page, the time from
releasing the mouse to the frame painted with the new margin), presses "fit", and saves
``design.png`` and ``latency.json``.  Needs the design extra, playwright and Debian's chromium.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
import _browser as br  # noqa: E402

DEFAULT_IMAGE = ROOT.parent / "shared" / "wings" / "mosquito_balrog_ae_aegypti_01.png"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("image", nargs="?", default=str(DEFAULT_IMAGE))
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures" / "design"))
    ap.add_argument("--drags", type=int, default=20)
    args = ap.parse_args(argv)
    if br.skip_reason():
        print(f"cannot run: {br.skip_reason()}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with br.design_server(args.image) as (url, _proc), br.browser_page(1400, 880) as page:
        br.wait_ready(page, url)
        lat, methods = [], []
        n = len(br.source_data(page, "kappa-points")["k"])
        for j in range(args.drags):
            lat.append(br.drag_point(page, 1 + j % (n - 2), (-1) ** j * (12 + 2 * (j % 5))))
            time.sleep(0.15)
            found = re.search(r"solve [0-9.]+ ms \((\w+)\)", br.status_text(page))
            methods.append(found.group(1) if found else "?")
        page.get_by_text("fit kappa to the outline").click()
        br.wait_until(page, lambda: "fit:" in br.info_text(page), 600_000, "the fit report")
        br.wait_envelope_shown(page)  # the screenshot shows the fit's envelope drawn
        fit = br.info_text(page)
        page.screenshot(path=str(out / "design.png"))
        errors = page.errors
    stats = {
        "image": Path(args.image).name,
        "drags": len(lat),
        "edit_to_redraw_ms": [round(v, 1) for v in lat],
        "median_ms": round(statistics.median(lat), 1),
        "max_ms": round(max(lat), 1),
        "p90_ms": round(sorted(lat)[int(0.9 * (len(lat) - 1))], 1),
        "solve_paths": {m: methods.count(m) for m in sorted(set(methods))},
        "fit": fit.strip().splitlines()[0] if fit.strip() else "",
        "page_errors": errors,
    }
    (out / "latency.json").write_text(json.dumps(stats, indent=2) + "\n")
    print(json.dumps({k: v for k, v in stats.items() if k != "edit_to_redraw_ms"}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
