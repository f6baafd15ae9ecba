"""Inference with veins (wingopt.inverse.veins): the vein moment against the forward vein model,
the fit's self-check, what the shape can and cannot tell about tensions, and the tension bound."""

import numpy as np
import pytest

import wingopt
from wingopt.imaging.smoothing import smooth_margin
from wingopt.inverse.veins import (
    fitted_geometry,
    infer_with_veins,
    roughness,
    vein_moments,
    vein_pressure_interval,
)
from wingopt.results import Status

KAPPA = wingopt.Stiffness.gaussian_bumps(0.03, [(0.06, 0.3, 0.2), (0.04, 0.75, 0.2)])
POS = [0.4, 0.6]


def _resampled(shape, n=1000, noise=0.0, seed=0):
    x, y = np.asarray(shape.x), np.asarray(shape.y)
    arc = np.r_[0, np.cumsum(np.hypot(np.diff(x), np.diff(y)))]
    u = np.linspace(0, arc[-1], n)
    pts = np.column_stack([np.interp(u, arc, x), np.interp(u, arc, y)])
    return pts + noise * np.random.default_rng(seed).standard_normal(pts.shape)


@pytest.fixture(scope="module")
def plain():
    return wingopt.solve(wingopt.Scene(stiffness=KAPPA))


@pytest.fixture(scope="module")
def pulled(plain):
    b = (0.4 * plain.chord, 0.02)
    veins = (
        wingopt.Vein(s=POS[0], anchor=b, tension=0.1),
        wingopt.Vein(s=POS[1], anchor=b, tension=0.06),
    )
    sh = wingopt.solve(wingopt.Scene(stiffness=KAPPA, veins=veins), segments=800, initial=plain)
    assert sh.success and sh.branch == "wing"
    return sh, veins, b


def test_vein_moment_matches_the_forward_vein_model(pulled):
    """kappa phi' of the forward solution (IPOPT on the action) equals -y + sum t_i G_i."""
    from types import SimpleNamespace

    sh, veins, b = pulled
    xy = np.column_stack([sh.x, sh.y]) / sh.length
    theta = np.arctan2(*np.diff(xy, axis=0).T[::-1])
    n = theta.size
    s = np.linspace(0, 1, n + 1)
    geom = SimpleNamespace(s=s, x=xy[:, 0], y=xy[:, 1], dphi=np.r_[0, np.diff(theta) * n, 0])
    G = vein_moments(geom, POS, np.array([b, b]))
    t = np.array([v.tension for v in veins])
    M = KAPPA(geom.s) * geom.dphi
    sel = (geom.s > 0.05) & (geom.s < 0.95)
    scale = np.max(np.abs(M))
    with_veins = np.max(np.abs(M - (-geom.y + G @ t))[sel]) / scale
    without = np.max(np.abs(M + geom.y)[sel]) / scale
    assert with_veins < 1e-3
    assert without > 10 * with_veins  # the vein term is needed


def test_shape_alone_does_not_identify_tensions(plain, pulled):
    """Two different (kappa, t) pairs rebuild the same margin: the data with veins are fitted
    by kappa alone and by kappa with veins equally well (both forward-solved, both checked)."""
    sh, veins, b = pulled
    est = wingopt.infer_stiffness(_resampled(sh, noise=3e-4))
    assert est.success
    g = fitted_geometry(est)
    bn = est.geometry.normalised.from_input(np.array([b, b]))
    ve = infer_with_veins(g, POS, bn, nodes=g.s.size)
    assert ve.success and ve.status is Status.SUCCESS
    assert ve.rebuild_error < 0.005 and ve.rebuild_error_alone < 0.005
    assert np.any(ve.tensions > 0.01)
    # the same fit on data without veins also "finds" tension: the prior, not the data, sets t
    est0 = wingopt.infer_stiffness(_resampled(plain, noise=3e-4))
    g0 = fitted_geometry(est0)
    ve0 = infer_with_veins(
        g0, POS, est0.geometry.normalised.from_input(np.array([b, b])), nodes=g0.s.size
    )
    assert ve0.success
    assert np.max(np.abs(ve0.tensions - ve.tensions)) < 0.5 * max(np.max(ve.tensions), 1e-9) + 0.05


def test_vein_fit_fails_its_check_when_the_rebuild_misses(pulled):
    sh, veins, b = pulled
    est = wingopt.infer_stiffness(_resampled(sh, noise=3e-4))
    g = fitted_geometry(est)
    bn = est.geometry.normalised.from_input(np.array([b, b]))
    # kappa forced nearly linear: the veins still rebuild it to about 1 % L (kappa alone: ~2 %),
    # which misses a 0.5 % allowance
    stiff = infer_with_veins(g, POS, bn, nodes=g.s.size, lam=1.0, max_rebuild_error=0.005)
    assert not stiff.success and stiff.status is Status.REBUILD_MISS
    assert stiff.rebuild_error > 0.005
    assert "miss" in stiff.message
    assert roughness(stiff.s, stiff.kappa) < roughness(est.s, est.kappa)
    unchecked = infer_with_veins(g, POS, bn, nodes=g.s.size, rebuild=False)
    assert not unchecked.success and "unchecked" in unchecked.message


def test_tension_bound_with_veins_contains_the_one_without(pulled):
    sh, veins, b = pulled
    est = wingopt.infer_stiffness(_resampled(sh, noise=3e-4))
    bn = est.geometry.normalised.from_input(np.array([b, b]))
    out = vein_pressure_interval(est.geometry, POS, bn)
    assert np.all(out["violation_veins"] <= out["violation_alone"] + 1e-12)
    lo0, hi0 = out["alone"]
    lo1, hi1 = out["veins"]
    assert lo1 <= lo0 and hi1 >= hi0


def test_bad_input(plain):
    geom = smooth_margin(_resampled(plain), smoothing=0.02)
    with pytest.raises(ValueError, match="differ in length"):
        vein_moments(geom, [0.3, 0.5], [[0.1, 0.0]])
    with pytest.raises(ValueError, match=r"in \(0, 1\)"):
        vein_moments(geom, [1.2], [[0.1, 0.0]])
    with pytest.raises(ValueError, match="differ in length"):
        infer_with_veins(geom, [0.3], [[0.1, 0.0]], landmarks=(1, 2), rebuild=False)


def test_shape_fit_with_veins_finds_a_strong_vein_and_no_vein_where_there_is_none(plain):
    """The shape-space refit with tensions: a vein pulling at 2 F bends the margin beyond what
    kappa alone reaches within its range (AIC prefers the veins, t > 0.5 F); the same kappa
    without the vein gives t = 0 and kappa alone (delta AIC = +2 k)."""
    from wingopt.inverse.veins import fit_shape_with_veins

    b = (0.5 * plain.chord, 0.0)
    out = {}
    for T in (0.0, 2.0):
        veins = (wingopt.Vein(s=0.5, anchor=b, tension=T),) if T else ()
        sh = wingopt.solve(wingopt.Scene(stiffness=KAPPA, veins=veins), segments=800, initial=plain)
        est = wingopt.infer_stiffness(_resampled(sh, noise=3e-4))
        assert est.success
        bn = est.geometry.normalised.from_input(np.array([b]))
        f = fit_shape_with_veins(est, [0.5], bn, tension_cap=6.0)
        assert f.success and f.status is Status.SUCCESS, f.message
        assert f.rebuild_error < 0.005
        assert f.misfit <= f.misfit_alone * (1 + 1e-6)
        out[T] = f
    assert out[0.0].tensions[0] == 0.0 and out[0.0].preferred == "kappa alone"
    assert out[0.0].delta_aic == pytest.approx(2.0, abs=0.01)
    assert out[2.0].tensions[0] > 0.5 and out[2.0].preferred == "veins"
