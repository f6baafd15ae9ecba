"""Demo: a few stable wing margins and every equilibrium of one profile.

``python -m problems.demo_margins [--out DIR]`` writes ``demo_margins.png`` and
``demo_equilibria.png`` (also run by ``wingopt reproduce``).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from problems import _problem_tools as pt
from wingopt.forward.branches import equilibria
from wingopt.forward.solve import solve
from wingopt.model import profiles
from wingopt.model.scene import Scene
from wingopt.model.stiffness import Stiffness

__all__ = ["run", "plot", "main"]

log = logging.getLogger(__name__)


def run(segments: int = 300) -> dict:
    """Solve the demo scenes; returns shapes and equilibria (nondimensional)."""
    cases = {
        "uniform kappa = 0.06": Stiffness.constant(0.06),
        "asymmetric bumps": profiles.asymmetric_bump(),
        "three domains (steps) x 1.6": profiles.step_profile(0.0).scaled(1.6),
        "two bumps, c = 3, second at 0.7": profiles.two_bump(3.0, 0.7),
    }
    shapes = {name: solve(Scene(stiffness=k), segments) for name, k in cases.items()}
    eq_profile = profiles.two_bump(2.0)
    eq = equilibria(Scene(stiffness=eq_profile), segments)
    return {"shapes": shapes, "equilibria": eq, "equilibria_profile": eq_profile}


def plot(result: dict, out: Path) -> list[Path]:
    """Draw the demo figures into ``out``; returns the PNG paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    fig, (ax, axk) = pt.subplots(1, 2, figsize=(10, 4.9))
    for name, sh in result["shapes"].items():
        (line,) = ax.plot(
            sh.x,
            sh.y,
            lw=2,
            label=f"{name} ({sh.branch}, {'stable' if sh.stable else 'unstable'}"
            + (", crosses itself)" if sh.self_intersecting else ")"),
        )
        axk.plot(sh.s, sh.kappa, color=line.get_color())
    ax.axhline(0, color="k", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x / L")
    ax.set_ylabel("y / L")
    ax.set_title("Stable wing margins at F = 1 (pinned-pinned)")
    # under both panels (inside, it covered the margins); the colours are shared
    fig.legend(
        *ax.get_legend_handles_labels(), loc="lower center", ncol=2, fontsize=8, frameon=False
    )
    axk.set_xlabel("s / L")
    axk.set_ylabel("kappa / (F L^2)")
    axk.set_title("Stiffness profiles")
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    paths.append(out / "demo_margins.png")
    fig.savefig(paths[-1], dpi=120)

    eq = result["equilibria"]
    fig, axes = pt.subplots(1, len(eq), figsize=(2.6 * len(eq), 2.45), squeeze=False)
    for a, sh in zip(axes[0], eq):
        a.plot(sh.x, sh.y, lw=2, color="tab:blue" if sh.stable else "tab:red")
        a.axhline(0, color="k", lw=0.6)
        a.set_aspect("equal")
        a.set_xlim(-1.05, 1.05)
        a.set_ylim(-0.6, 0.6)
        a.set_title(
            f"{sh.branch}\n{'stable' if sh.stable else f'{sh.unstable_directions} unstable dir.'}\n"
            f"action {sh.action:.3f}",
            fontsize=8,
        )
        a.set_xticks([])
        a.set_yticks([])
    fig.suptitle(
        "All equilibria of one profile (two bumps, c = 2) at F = 1: blue stable, red saddle; "
        "'looped' margins cross themselves (no wing)",
        fontsize=9,
    )
    fig.tight_layout()
    paths.append(out / "demo_equilibria.png")
    fig.savefig(paths[-1], dpi=120)
    return paths


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m problems.demo_margins", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    parser.add_argument("--segments", type=int, default=300, help="segments per margin")
    args = parser.parse_args(argv)
    paths = plot(run(args.segments), Path(args.out))
    for p in paths:
        log.info("wrote %s", p)
    return 0


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    raise SystemExit(main())
