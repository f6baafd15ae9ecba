"""Import time of ``import wingopt`` against its core dependencies, each in a fresh process.

    python benchmarks/import_time.py [--repeats 9] [--write]

Alternates the two commands ``--repeats`` times (so machine load hits both alike) and reports
the medians and their ratio, with the modules ``import wingopt`` must not load (pyplot,
mplot3d, scipy.stats, scipy.signal).  ``--write`` writes ``benchmarks/import_time_results.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _report import publish  # noqa: E402

PEERS = "import casadi, numpy, scipy.optimize, scipy.integrate, skimage.measure"
OURS = "import wingopt"
HEAVY = ("matplotlib.pyplot", "mpl_toolkits.mplot3d", "scipy.stats", "scipy.signal")


def wall(code: str) -> float:
    """Seconds of a fresh interpreter running ``code`` (interpreter start included)."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, env=os.environ.copy())
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args(argv)
    base = wall("pass")
    ours, peers = [], []
    for _ in range(args.repeats):
        ours.append(wall(OURS))
        peers.append(wall(PEERS))
    loaded = subprocess.run(
        [
            sys.executable,
            "-c",
            f"import sys, wingopt; print([m for m in {HEAVY!r} if m in sys.modules])",
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    mo, mp = float(np.median(ours)), float(np.median(peers))
    load = os.getloadavg()[0]
    lines = [
        "# Import time (`python benchmarks/import_time.py --write`)",
        "",
        f"Machine: {platform.node()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
        f"1-minute load average at the end {load:.1f}.  Each command in a fresh interpreter, "
        f"alternated, {args.repeats} times; medians (interpreter start, {base:.3f} s, included).",
        "",
        "| command | median s | min s | max s |",
        "|---|---|---|---|",
        f"| `{OURS}` | {mo:.3f} | {min(ours):.3f} | {max(ours):.3f} |",
        f"| `{PEERS}` | {mp:.3f} | {min(peers):.3f} | {max(peers):.3f} |",
        "",
        f"**Ratio** `import wingopt` / core dependencies: {mo / mp:.2f}x (median over median).",
        "",
        f"Heavy modules loaded by `import wingopt` (of {', '.join(HEAVY)}): {loaded}.",
        "",
    ]
    if args.write:
        publish(lines, HERE / "import_time_results.md")
    else:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
