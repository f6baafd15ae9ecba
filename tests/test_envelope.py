"""The envelope of every kappa that fits (wingopt.inverse.envelope) and the resolution independence of the estimate.

Real outlines: the shipped CC BY 4.0 mosquito wing (tests/data/wings) always, the shared
photographs when ../shared/wings is there.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import wingopt
from problems import wings_dir
from wingopt.imaging.margin import load_margin
from wingopt.imaging.smoothing import IMAGE_MIN_WIDTH, smooth_margin
from wingopt.inverse.envelope import (
    AdmissibleSet,
    admissible_members,
    harmonic_mean,
    stiffness_envelope,
    window_weights,
)
from wingopt.inverse.estimators import ShapeSpace
from wingopt.inverse.fit import fit_shape, misfit_floor
from wingopt.inverse.infer import infer_stiffness
from wingopt.studies import synthetic_margin

HERE = Path(__file__).resolve().parent
MOSQUITO = sorted((HERE / "data" / "wings").glob("*.png"))
SHARED = wings_dir()


def _mosquito_geom():
    if not MOSQUITO:
        pytest.skip("no shipped wing image under tests/data/wings")
    pts, _ = load_margin(MOSQUITO[0])
    return smooth_margin(pts, min_width=IMAGE_MIN_WIDTH)


@pytest.fixture(scope="module")
def mosquito_fit():
    return fit_shape(_mosquito_geom(), 0.0, segments=120, fix_chord=0.01)


def test_window_weights_tile_and_harmonic_mean_of_a_constant():
    W = window_weights(120, [0.05, 0.5, 0.95], 0.1)
    assert np.allclose(W.sum(axis=1), 1.0)
    s = np.linspace(0, 1, 50)
    assert np.allclose(harmonic_mean(s, np.full_like(s, 0.3), [0.1, 0.5, 0.9], 0.1), 0.3)
    # a two-level profile: the harmonic mean over a stretch straddling the step
    k = np.where(s < 0.5, 1.0, 4.0)
    s2 = np.r_[0.0, 0.5 - 1e-9, 0.5 + 1e-9, 1.0]
    k2 = np.r_[1.0, 1.0, 4.0, 4.0]
    assert harmonic_mean(s2, k2, [0.5], 0.2)[0] == pytest.approx(
        1.0 / (0.5 / 1.0 + 0.5 / 4.0), rel=1e-3
    )
    assert k.size == s.size


@pytest.mark.parametrize("N", [12, 60])
def test_the_extremisers_blockwise_jacobian_is_casadis_own(N):
    """The constraint Jacobian the extremisers use (built by blocks of rows) has CasADi's own
    sparsity and values (the whole Jacobian by CasADi's AD) at random points."""
    import casadi as ca

    from wingopt.inverse.envelope import _extremiser_problem

    prob, _, jac = _extremiser_problem(N)
    whole = ca.Function("whole", [prob["x"], prob["p"]], [ca.jacobian(prob["g"], prob["x"])])
    assert jac.sparsity_out(1) == whole.sparsity_out(0)
    rng = np.random.default_rng(N)
    for _ in range(3):
        w = rng.uniform(0.2, 1.5, prob["x"].numel())
        p = rng.uniform(0.2, 1.5, prob["p"].numel())
        g, J = jac(w, p)
        J0 = whole(w, p)
        a, b = np.asarray(J.nonzeros()), np.asarray(J0.nonzeros())
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * np.max(np.abs(b)))
        assert np.array_equal(
            np.asarray(g).ravel(),
            np.asarray(ca.Function("g", [prob["x"], prob["p"]], [prob["g"]])(w, p)).ravel(),
        )


def test_misfit_floor_adds_back_the_absorbed_noise():
    assert misfit_floor(0.9e-8, 1e-4, 100, 1000) == pytest.approx(1.0e-8)  # + sigma^2 N / M
    assert misfit_floor(1e-8, 1e-4, 2000, 1000) == pytest.approx(2e-8)  # at most all the noise


def test_envelope_contains_the_estimate_and_random_members(mosquito_fit):
    env = stiffness_envelope(mosquito_fit)
    assert env.success, env.message
    assert np.all(env.lower <= env.estimate * (1 + 1e-9)) and np.all(
        env.estimate <= env.upper * (1 + 1e-9)
    )
    members = admissible_members(mosquito_fit, 6, seed=1)
    assert len(members) >= 4
    c = (env.s > 0.1) & (env.s < 0.9)  # the stretches at the hinges carry no guarantee
    for sj, kj in members:
        # a member differs from the estimate, and still lies inside the envelope at its resolution
        assert np.max(np.abs(np.log(kj / mosquito_fit.kappa))) > 1e-3
        inside = env.contains(sj, kj, rtol=1e-3)
        assert inside[c].all(), (inside, env.message)


def test_the_model_with_the_tube_stands_on_a_real_outline(mosquito_fit):
    """On a photograph the tube binds: the default envelope takes the model with the tube on
    most stretches and IPOPT on few, and on the stretches inside [0.1, 0.9] its bounds contain
    IPOPT's extremes (within 0.03 decade) and identify the same stretches."""
    lin = stiffness_envelope(mosquito_fit)
    ipo = stiffness_envelope(mosquito_fit, method="ipopt")
    assert lin.success and ipo.success
    c = (lin.s > 0.1) & (lin.s < 0.9)
    assert lin.tubed.sum() >= lin.s.size // 2 and not (lin.tubed & lin.refined).any()
    assert not ipo.tubed.any() and ipo.refined.all()
    assert lin.solves <= ipo.solves // 2, (lin.solves, ipo.solves)
    narrower = np.r_[np.log10(lin.lower / ipo.lower)[c], np.log10(ipo.upper / lin.upper)[c]]
    assert narrower.max() < 0.03, narrower
    assert np.array_equal(lin.identified[c], ipo.identified[c])
    assert lin.identified[c].sum() >= 3


def test_envelope_widens_as_the_resolution_length_shrinks(mosquito_fit):
    widths = [
        np.median(stiffness_envelope(mosquito_fit, length=l).width) for l in (0.25, 0.1, 0.05)
    ]
    assert widths[0] < widths[1] < widths[2], widths
    assert widths[0] < 1.0  # informative at 0.25 L


def test_fits_with_another_cap_and_the_estimate_lie_inside(mosquito_fit):
    env = stiffness_envelope(mosquito_fit)
    adm = AdmissibleSet(mosquito_fit)
    assert adm.contains(mosquito_fit.kappa)  # the estimate is a member of its own set
    other = fit_shape(_mosquito_geom(), 0.0, segments=120, fix_chord=0.01, contrast=50.0)
    inside = env.contains(other.s, other.kappa, rtol=1e-3)
    c = (env.s > 0.1) & (env.s < 0.9)
    assert inside[c].mean() >= 0.9


def test_estimate_converges_in_N_and_lies_in_the_other_envelope():
    geom = _mosquito_geom()
    fits = {N: fit_shape(geom, 0.0, segments=N, fix_chord=0.01) for N in (120, 240)}
    sg = np.linspace(0.1, 0.9, 81)
    lk = {N: np.interp(sg, f.s, np.log10(f.kappa)) for N, f in fits.items()}
    d = np.abs(lk[120] - lk[240])
    assert np.median(d) < 0.02 and d.max() < 0.1, (np.median(d), d.max())
    env = {N: stiffness_envelope(f) for N, f in fits.items()}
    c = (env[120].s > 0.1) & (env[120].s < 0.9)
    assert env[120].contains(fits[240].s, fits[240].kappa)[c].mean() >= 0.95
    assert env[240].contains(fits[120].s, fits[120].kappa)[c].mean() >= 0.95
    # the change from N to 2N is small next to the envelope
    change = np.abs(np.log10(env[120].estimate / env[240].estimate))
    assert np.median(change[c]) < 0.25 * np.median(env[120].width[c])


def test_infer_stiffness_attaches_the_envelope():
    if not MOSQUITO:
        pytest.skip("no shipped wing image")
    est = infer_stiffness(MOSQUITO[0], band="envelope")
    assert est.success and est.band_kind == "envelope"
    assert est.band.shape == (2, est.s.size) and est.identified.shape == est.s.shape
    assert np.all(est.band[0] <= est.band[1])
    assert est.identified.mean() >= 0.5
    env = est.envelope
    assert env.length == pytest.approx(0.1)
    lo, hi, ident = env.on(est.s)
    assert np.array_equal(ident, est.identified)


def test_bad_envelope_requests():
    with pytest.raises(ValueError, match="band='envelope'"):
        infer_stiffness(
            np.column_stack([np.linspace(0, 1, 50), np.sin(np.linspace(0, np.pi, 50))]),
            method="lsq",
            band="envelope",
        )
    with pytest.raises(ValueError, match="resolution_length"):
        infer_stiffness(np.zeros((20, 2)), band="envelope", resolution_length=2.0)
    with pytest.raises(ValueError, match="band"):
        infer_stiffness(np.zeros((20, 2)), band="envelopes")
    for bad in (1, -2, 10**6):
        with pytest.raises(ValueError, match="band"):
            infer_stiffness(np.zeros((20, 2)), band=bad)
    with pytest.raises(TypeError, match="fit"):
        stiffness_envelope("not a fit")


SHARED_DROSOPHILA = sorted(SHARED.glob("drosophila_*.jpg")) if SHARED.is_dir() else []


@pytest.mark.slow
@pytest.mark.skipif(not SHARED_DROSOPHILA, reason="../shared/wings is not there")
@pytest.mark.parametrize("path", SHARED_DROSOPHILA[:2], ids=lambda p: p.stem)
def test_real_wing_estimate_is_resolution_independent(path):
    """kappa at N and 2N on a real photograph: close, and inside each other's envelope."""
    est = {
        N: infer_stiffness(path, method=ShapeSpace(segments=N), band="envelope") for N in (120, 240)
    }
    assert all(e.success for e in est.values()), [e.message for e in est.values()]
    m = (est[120].s >= 0.1) & (est[120].s <= 0.9)
    d = np.abs(np.log10(est[120].kappa[m] / est[240].kappa[m]))
    assert np.median(d) < 0.1
    e1, e2 = est[120].envelope, est[240].envelope
    c = (e1.s > 0.1) & (e1.s < 0.9)
    assert e1.contains(*(est[240].curve.s_joints, est[240].curve.kappa_joints))[c].mean() >= 0.95
    assert e2.contains(*(est[120].curve.s_joints, est[120].curve.kappa_joints))[c].mean() >= 0.95
    assert est[120].identified[m].mean() >= 0.3  # pooled over the photographs: benchmarks/


def _poor_case():
    return np.load(HERE / "data" / "synthetic" / "poor_local_optimum.npz")


def test_a_fit_on_a_noise_following_smoothing_is_marked_undetermined():
    """A model-made margin (noise 3.7e-4 L) whose GCV smoothing follows the noise (window 0.9 %
    of L, the curve 2 % longer than the margin): fitted on that smoothing (given as a width, so
    that it is kept) the unregularised fit settles on a polygon (misfit floor about 0.003 L) and
    kappa is off by up to 0.25 decade while the estimate rebuilds and reports success.  The
    envelope must say so: it contains the truth's K_l on the stretches inside [0.1, 0.9] and
    identifies few of them."""
    case = _poor_case()
    window = smooth_margin(case["points"]).window  # what GCV picks on this margin
    est = infer_stiffness(case["points"], smoothing=window, band="envelope")
    assert est.second_smoothing is None  # a given width is kept
    env = est.envelope
    c = (env.s > 0.1) & (env.s < 0.9)
    truth = case["Kt"]  # K_l of the true kappa on these stretches, estimate's frame
    assert np.allclose(env.s, case["centres"])
    assert est.shape_fit.misfit_floor > 5 * est.shape_fit.noise
    inside = (truth >= env.lower * (1 - 1e-6)) & (truth <= env.upper * (1 + 1e-6))
    assert inside[c].all(), (np.log10(env.lower), np.log10(truth), np.log10(env.upper))
    assert env.identified[c].mean() <= 0.25


def test_a_noise_following_smoothing_is_smoothed_again_and_kappa_recovered():
    """The same margin through the default pipeline: the fit lies far from the data (floor > 2
    sigma) and GCV's curve is longer than the noise rule's, so the estimate is repeated on the
    noise rule's smoothing, whose fit lies at the noise level and whose K_l follows the truth's
    (0.25 decade off before); the envelope contains the truth and now identifies the stretches."""
    case = _poor_case()
    est = infer_stiffness(case["points"], band="envelope")
    assert est.success, est.message
    second = est.second_smoothing
    assert second.kept == "noise" and second.length_inflation > 0.01, second
    assert second.misfit_floor_noise < 0.3 * second.misfit_floor_gcv
    fit = est.shape_fit
    assert fit.misfit_floor < 1.5 * fit.noise
    env = est.envelope
    c = (env.s > 0.1) & (env.s < 0.9)
    truth = case["Kt"]
    assert np.allclose(env.s, case["centres"])
    K = harmonic_mean(est.s, est.kappa, env.s, env.length)
    assert np.max(np.abs(np.log10(K[c] / truth[c]))) < 0.05, np.log10(K / truth)
    inside = (truth >= env.lower * (1 - 1e-6)) & (truth <= env.upper * (1 + 1e-6))
    assert inside[c].all(), (np.log10(env.lower), np.log10(truth), np.log10(env.upper))
    assert env.identified[c].mean() >= 0.75


@pytest.fixture(scope="module")
def noisy_synthetic():
    """A model-made margin (two-bump kappa, shot by the independent integrator) with contour
    noise 3e-4 L, and its true kappa."""
    k = wingopt.Stiffness.gaussian_bumps(0.04, [(0.08, 0.3, 0.12), (0.05, 0.7, 0.1)])
    xy, _ = synthetic_margin(k, points=600)
    rng = np.random.default_rng(7)
    return xy + 3e-4 * rng.standard_normal(xy.shape), k


def test_linearised_envelope_agrees_with_ipopt_and_contains_the_truth(noisy_synthetic):
    """On a noisy model-made margin the tube does not bind, the linearised model stands on the
    stretches inside [0.1, 0.9], its bounds lie within 0.03 decade of IPOPT's extremes on every
    stretch, it identifies the same stretches, contains the truth's K_l and random admissible
    members, and costs a small fraction of the IPOPT envelope's solves."""
    pts, k = noisy_synthetic
    est = infer_stiffness(pts, band="none")
    fit = est.shape_fit
    lin = stiffness_envelope(fit)
    ipo = stiffness_envelope(fit, method="ipopt")
    assert lin.success and ipo.success
    c = (lin.s > 0.1) & (lin.s < 0.9)
    assert not lin.refined[c].any(), lin.message
    d = np.log10(np.r_[lin.lower[c] / ipo.lower[c], lin.upper[c] / ipo.upper[c]])
    assert np.max(np.abs(d)) < 0.03, d
    assert np.array_equal(lin.identified[c], ipo.identified[c])
    assert lin.solves == 0 and ipo.solves >= 2 * lin.s.size
    s = np.linspace(0, 1, 2001)
    kt = k(1 - s if est.reversed_fit else s)
    Kt = harmonic_mean(s, kt, lin.s, lin.length)
    assert ((Kt >= lin.lower) & (Kt <= lin.upper))[c].all(), (lin.lower, Kt, lin.upper)
    for sj, kj in admissible_members(fit, 4, seed=3):
        assert lin.contains(sj, kj, rtol=1e-3)[c].all()


def test_the_default_band_is_the_envelope_and_none_opts_out(noisy_synthetic):
    pts, _ = noisy_synthetic
    est = infer_stiffness(pts)
    assert est.band_kind == "envelope" and est.envelope is not None
    assert est.identified is not None and est.identified.shape == est.s.shape
    for off in (0, "none"):
        plain = infer_stiffness(pts, band=off)
        assert plain.band is None and plain.envelope is None and plain.identified is None
    assert infer_stiffness(pts, method="lsq", rebuild=False).band is None  # auto: no envelope
