"""Round trips, invariances, method agreement, tension interval and bad input for inference."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import wingopt
from wingopt import profiles
from wingopt.inverse import (
    MomentLeastSquares,
    OutputFit,
    ShapeSpace,
    infer_stiffness,
)
from wingopt.inverse.bootstrap import bootstrap_kappa
from wingopt.inverse.estimators import ROUND_TRIP_TOLERANCE
from wingopt.inverse.estimators.closed import closed_form
from wingopt.inverse.estimators.lsq import (
    active_set_nnls,
    moment_least_squares,
    moment_least_squares_sweep,
)
from wingopt.inverse.estimators.shape import fit_in_frame
from wingopt.results import Status
from wingopt.results.shape import hausdorff
from wingopt.studies import synthetic_margin


@pytest.fixture(scope="module")
def asym():
    kf = profiles.asymmetric_bump()
    xy, _ = synthetic_margin(kf, points=1000)
    return kf, xy


def _err(est, kf):
    sel = (est.s >= 0.1) & (est.s <= 0.9)
    kt = kf(est.s)
    return float(np.max(np.abs(est.kappa - kt)[sel]) / kt[sel].max())


@pytest.mark.parametrize("sigma", [0.0, 1e-4, 1e-3])
@pytest.mark.parametrize("method", ["paper", "closed", "lsq", "output", "shape"])
def test_round_trip(asym, sigma, method):
    tol = ROUND_TRIP_TOLERANCE[sigma].get(method)
    if tol is None:
        pytest.skip("no tolerance stated for the paper's scheme on noisy data")
    kf, xy = asym
    pts = xy + sigma * np.random.default_rng(3).standard_normal(xy.shape)
    smoothing = "noise" if sigma >= 1e-3 else "gcv"  # see the inference module docstring
    est = infer_stiffness(
        pts, method=method, smoothing=smoothing, rebuild=method in ("output", "shape")
    )
    assert _err(est, kf) < tol
    if method in ("output", "shape"):
        assert est.success and est.status is Status.SUCCESS and est.rebuild_error < 0.01


def test_step_profile_round_trip():
    kf = profiles.step_profile(0.05).scaled(1.6)
    xy, _ = synthetic_margin(kf, points=800)
    est = infer_stiffness(xy, method="lsq")
    assert _err(est, kf) < 0.02
    assert est.rebuild_error < 1e-3


def test_rebuild_matches_wingopt_solve(asym):
    kf, xy = asym
    est = infer_stiffness(xy)
    shape = wingopt.solve(wingopt.Scene(stiffness=est.stiffness()), segments=400)
    other = np.column_stack([shape.x, shape.y])
    assert hausdorff(other, est.rebuilt_normalised) < 2e-3


def test_paper_agrees_clean_and_drifts_noisy(asym):
    kf, xy = asym
    a = infer_stiffness(xy, method="paper", rebuild=False)
    b = infer_stiffness(xy, method="closed", rebuild=False)
    sel = (a.s > 0.05) & (a.s < 0.95)
    assert np.max(np.abs(a.kappa - b.kappa)[sel]) < 1e-3 * b.kappa.max()
    # noisy data with a fixed light smoothing: the integrated scheme drifts from the balance
    pts = xy + 1e-4 * np.random.default_rng(0).standard_normal(xy.shape)
    a = infer_stiffness(pts, method="paper", smoothing=0.05, rebuild=False)
    b = infer_stiffness(pts, method="closed", smoothing=0.05, rebuild=False)
    dev = np.abs(a.kappa - b.kappa) / b.kappa.max()
    assert np.nanmax(dev[sel]) > 0.05  # drift: (a) no longer tracks the balance
    assert a.residual > 10 * b.residual


@settings(
    max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    angle=st.floats(0, 2 * np.pi),
    scale=st.floats(0.01, 1000),
    shift=st.floats(-1e3, 1e3),
    mirror=st.booleans(),
    reverse=st.booleans(),
    density=st.sampled_from([500, 1000]),
)
def test_invariance(asym, angle, scale, shift, mirror, reverse, density):
    kf, xy = asym
    ref = infer_stiffness(xy, method="closed", smoothing=0.02, rebuild=False)
    t = np.linspace(0, 1, density)
    s0 = np.linspace(0, 1, xy.shape[0])
    q = np.column_stack([np.interp(t, s0, xy[:, 0]), np.interp(t, s0, xy[:, 1])])
    if mirror:
        q[:, 1] = -q[:, 1]
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    q = scale * q @ R.T + shift
    if reverse:
        q = q[::-1]
    est = infer_stiffness(q, method="closed", smoothing=0.02, rebuild=False)
    k = est.kappa[::-1] if reverse else est.kappa
    sel = (est.s > 0.05) & (est.s < 0.95)
    assert np.max(np.abs(k - ref.kappa)[sel]) < 5e-3 * ref.kappa.max()


def test_rebuilt_in_input_coordinates(asym):
    kf, xy = asym
    q = 250.0 * xy[::-1] @ np.array([[0.0, 1.0], [-1.0, 0.0]]) + [40.0, 7.0]
    est = infer_stiffness(q)
    assert est.rebuilt.shape[1] == 2
    assert np.allclose(est.rebuilt[0], q[0], atol=1e-6 * 250)
    assert hausdorff(est.rebuilt, q) / 250.0 < 1e-3


def test_pressure_interval_closed_form_check(asym):
    kf, xy = asym
    lo, hi = wingopt.pressure_interval(xy)
    lo_s, hi_s = wingopt.pressure_interval(xy, violation_tolerance="strict")
    assert lo == -np.inf and lo_s == -np.inf  # tension unbounded for clean shapes
    assert 0.3 < hi < 1.6 and abs(hi - hi_s) < 2e-3
    # just inside the bound, the closed-form kappa >= 0 on the window; just outside, not
    geom = wingopt.imaging.smoothing.smooth_margin(xy)
    sel = (geom.s >= 0.05) & (geom.s <= 0.95)
    kin, _ = closed_form(geom, 0.99 * hi_s / geom.chord)
    kout, _ = closed_form(geom, 1.05 * hi_s / geom.chord)
    assert kin[sel].min() >= 0 > kout[sel].min()


def test_pressure_round_trip():
    kf = profiles.asymmetric_bump()
    xy, _ = synthetic_margin(kf, pressure=0.5, points=800)
    est = infer_stiffness(xy, pressure=0.5, method="lsq")
    assert _err(est, kf) < 0.03
    assert est.rebuild_error < 1e-3
    lo, hi = wingopt.pressure_interval(xy)
    assert lo < est.total_pressure < hi


def test_band_covers(asym):
    kf, xy = asym
    pts = xy + 1e-4 * np.random.default_rng(5).standard_normal(xy.shape)
    est = infer_stiffness(pts, method="lsq", band=8, rebuild=False)
    lo, hi = est.band
    sel = (est.s > 0.1) & (est.s < 0.9)
    assert np.all(lo[sel] <= hi[sel])
    assert np.mean((lo[sel] <= est.kappa[sel] + 1e-12) & (est.kappa[sel] <= hi[sel] + 1e-12)) > 0.8


def test_output_domains_profile():
    kf = profiles.step_profile(0.03).scaled(1.6)
    xy, _ = synthetic_margin(kf, points=600)
    est = infer_stiffness(xy, method=OutputFit(profile="domains"), rebuild=False)
    assert np.allclose(est.info["domain_boundaries"], [0.3, 0.7], atol=0.03)
    assert np.allclose(est.info["domain_values"], 1.6 * np.array([0.08, 0.03, 0.06]), rtol=0.1)


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros((5, 2)) + np.arange(5)[:, None], "at least 10"),
        (
            np.array([[0.0, 0.0]] * 3 + [[np.nan, 1.0]] + [[i, i * 0.5] for i in range(4, 20)]),
            "NaN",
        ),
        ("abc", "points: no file"),
        (np.zeros((20, 3)), "shape"),
    ],
)
def test_bad_points(bad, match):
    with pytest.raises((ValueError, TypeError), match=match):
        infer_stiffness(bad)


def test_self_intersecting():
    t = np.linspace(0, 2 * np.pi * 0.95, 200)
    fig8 = np.column_stack([np.sin(t), np.sin(t) * np.cos(t)])
    with pytest.raises(ValueError, match="self-intersecting"):
        infer_stiffness(fig8)


def test_bad_arguments(asym):
    kf, xy = asym
    with pytest.raises(ValueError, match="method"):
        infer_stiffness(xy, method="magic")
    with pytest.raises(TypeError, match="pressure"):
        infer_stiffness(xy, pressure="high")
    with pytest.raises(ValueError, match="window"):
        wingopt.pressure_interval(xy, window=(0.9, 0.1))


def _rel_l2(est_s, est_k, kf, flip=False):
    sel = (est_s >= 0.1) & (est_s <= 0.9)
    kt = kf(1 - est_s if flip else est_s)
    return float(np.linalg.norm((est_k - kt)[sel]) / np.linalg.norm(kt[sel]))


@pytest.mark.parametrize("contrast", [3.0, 10.0])
def test_default_method_recovers_strong_contrast_under_noise_and_transforms(contrast):
    """Wing-like profiles with kappa max/min up to 10, noise 1e-4 L, random rotation, scale and
    reversal: the default method is within 8 % relative L2 on [0.1, 0.9] and says success."""
    kf = profiles.contrast_profile(contrast)
    ks = np.linspace(0, 1, 2001)
    assert 0.7 * contrast < kf(ks).max() / kf(ks).min() < 1.1 * contrast
    xy, _ = synthetic_margin(kf, points=1000)
    rng = np.random.default_rng(int(contrast))
    a = rng.uniform(0, 2 * np.pi)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    scale = rng.uniform(10, 500)
    pts = scale * (xy + 1e-4 * rng.standard_normal(xy.shape)) @ R.T
    for flip in (False, True):
        est = infer_stiffness(pts[::-1] if flip else pts)
        assert est.success and est.rebuild_error < 0.01, est.message
        assert _rel_l2(est.s, est.kappa, kf, flip) < 0.08


def test_straight_margin_says_kappa_is_undetermined():
    x = np.linspace(0, 1, 200)
    est = infer_stiffness(np.column_stack([x, 1e-4 * np.sin(7 * x)]))
    assert not est.success and est.status is Status.UNDETERMINED
    assert np.all(np.isnan(est.kappa))
    with pytest.raises(ValueError, match="no kappa"):
        est.stiffness()


def _notched(depth):
    t = np.linspace(0, np.pi, 800)
    xy = np.column_stack([0.5 - 0.5 * np.cos(t), 0.35 * np.sin(t)])
    xy[:, 1] -= depth * np.exp(-(((t - 1.6) / 0.12) ** 2))
    return xy, float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


def test_unreachable_margin_is_reported_as_a_miss():
    """A notch 8 % of L deep: no p = 0 pinned margin comes within 2 % of L of it, so the estimate must fail."""
    xy, _ = _notched(0.12)
    est = infer_stiffness(xy)
    assert not est.success
    # either the rebuild misses the data, or the fitted curve is not the equilibrium of its kappa
    assert est.status in (Status.REBUILD_MISS, Status.NOT_AN_EQUILIBRIUM)
    assert (
        est.rebuild_error > est.max_rebuild_error
        or est.equilibrium_error > 0.5 * est.max_rebuild_error
    )


def test_minimax_refits_reach_a_notch_least_squares_misses():
    """A notch 4.4 % of L deep: the least-squares fit's rebuild misses it by more than 2 % of L;
    Lawson's minimax refits split the notch and pass, by a distance measured here independently."""
    xy, L = _notched(0.06)
    lsq = infer_stiffness(xy, method=ShapeSpace(minimax_rounds=0))
    assert not lsq.success and lsq.status is Status.REBUILD_MISS
    est = infer_stiffness(xy)
    assert est.success and est.info["minimax_refits"] > 0, est.message
    assert hausdorff(est.rebuilt, xy) / L <= est.max_rebuild_error
    assert est.rebuild_error < lsq.rebuild_error


def test_card_lsq_is_available_and_honest(asym):
    """The kappa >= 0 least squares stays available; whatever it returns, success matches the check."""
    kf, xy = asym
    est = infer_stiffness(xy, method="lsq")
    assert est.success == (est.rebuild_error <= est.max_rebuild_error)


def test_a_fit_of_the_reversed_margin_maps_back(asym):
    """The second start of the shape fit (the margin traversed the other way round), mapped
    back to the margin's own frame: its nodes lie on the data, its kappa is the truth's, and
    the forward equilibrium of that kappa, placed at its first node, is that curve."""
    from wingopt.imaging.smoothing import smooth_margin
    from wingopt.inverse import fit as shape_fit

    kf, xy = asym
    geom = smooth_margin(xy)
    back = smooth_margin(
        geom.normalised.to_input(geom.data)[::-1], smoothing=geom.window, samples=geom.s.size
    )
    assert abs(back.width - geom.width) < 1e-3 * geom.width  # the same smoothing
    assert abs(back.normalised.scale / geom.normalised.scale - 1) < 1e-3  # and the same length
    other = shape_fit.fit_shape(back, 0.0, segments=120)
    theta, nodes, sj, kj = fit_in_frame(other, geom, True)
    assert hausdorff(nodes, geom.data) < 2e-3
    sel = (sj >= 0.1) & (sj <= 0.9)
    assert np.max(np.abs(kj - kf(sj))[sel]) / kf(sj)[sel].max() < 0.02
    M = 2 * theta.size
    th0 = np.interp((np.arange(M) + 0.5) / M, (np.arange(theta.size) + 0.5) / theta.size, theta)
    raw = shape_fit.equilibrium(shape_fit.resample_kappa(sj[1:-1], kj[1:-1], M), th0)
    assert raw.success
    assert hausdorff(np.column_stack([raw.x, raw.y]) + nodes[0], nodes) < 3e-3


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n=st.integers(2, 30), warm=st.booleans())
def test_active_set_nnls_is_nnls_or_declines(seed, n, warm):
    """The tension sweep's active-set solver, from any guess: NNLS's minimiser to round-off, or None."""
    from scipy.optimize import nnls

    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n + 5, n))
    b = rng.standard_normal(n + 5)
    ref = nnls(A, b)[0]
    guess = ref > 0 if warm else rng.random(n) < 0.5
    x = active_set_nnls(A.T @ A, A.T @ b, guess)
    if x is not None:
        assert np.all(x >= 0)
        assert np.allclose(x, ref, atol=1e-8 * max(1.0, np.abs(ref).max()))
    if warm:
        assert x is not None  # from the right set: one solve, certified


def test_tension_sweep_equals_one_fit_per_pressure(asym):
    """The sweep's shared factorisations and warm active sets give each pressure's own
    kappa >= 0 least squares (GCV lambda, NNLS), and kappa >= 0 is active somewhere."""
    from wingopt.imaging.smoothing import smooth_margin

    _, xy = asym
    geom = smooth_margin(xy + 1e-4 * np.random.default_rng(5).standard_normal(xy.shape))
    ps = np.linspace(-5.0, 20.0, 11)  # outward pressure above ~5 drives kappa to 0
    sweep = moment_least_squares_sweep(geom, ps)
    one = np.array([moment_least_squares(geom, float(p))[0] for p in ps])
    assert np.max(np.abs(sweep - one)) <= 1e-9 * np.max(np.abs(one))
    assert np.any(one <= 0.0)


def test_bootstrap_band_is_the_reported_estimators(asym):
    """The band re-runs the reported method with its own options: a heavily regularised least
    squares' band holds its own (flattened) kappa, not the GCV fit's, which it excludes."""
    kf, xy = asym
    pts = xy + 1e-4 * np.random.default_rng(5).standard_normal(xy.shape)
    stiff = MomentLeastSquares(regularisation=1e-3)
    est = infer_stiffness(pts, method=stiff, band=10, rebuild=False)
    gcv = infer_stiffness(pts, method="lsq", rebuild=False)
    assert est.band_kind == "bootstrap" and est.info["band"]["replicates"] == 10
    lo, hi = est.band
    sel = (est.s > 0.1) & (est.s < 0.9)
    inside = lambda k: np.mean((lo[sel] <= k[sel] + 1e-12) & (k[sel] <= hi[sel] + 1e-12))  # noqa: E731
    assert (
        np.max(np.abs(est.kappa - gcv.kappa)[sel]) > 0.1 * gcv.kappa[sel].max()
    )  # two different estimators
    assert inside(est.kappa) > 0.8 and inside(gcv.kappa) < 0.1
    assert infer_stiffness(pts, method="lsq", rebuild=False).band_kind is None


def test_default_method_bootstraps_the_shape_fit(asym):
    """With the default method the replicates are shape fits: every replicate's kappa is positive
    everywhere (the shape fit's kappa is exp of a fit; the kappa >= 0 least squares reaches 0)."""
    kf, xy = asym
    pts = xy + 1e-4 * np.random.default_rng(6).standard_normal(xy.shape)
    est = infer_stiffness(pts, band=3, rebuild=False)
    assert est.method == "shape" and est.band_kind == "bootstrap"
    reps = bootstrap_kappa(pts, method=ShapeSpace(), replicates=3, geom=est.geometry)
    assert reps.shape == (3, est.s.size) and np.all(reps > 0)
    q = np.nanquantile(reps, [0.05, 0.95], axis=0)
    assert np.allclose(est.band, q, rtol=1e-9, atol=0)  # the same replicates (to round-off)
    sel = (est.s > 0.1) & (est.s < 0.9)
    assert np.median(np.abs(np.log(np.median(reps, axis=0)[sel] / est.kappa[sel]))) < 0.1


@pytest.mark.parametrize(
    "band, error",
    [("envelopes", ValueError), (-1, ValueError), (True, TypeError), (2.5, TypeError)],
)
def test_bad_band_names_the_argument(asym, band, error):
    with pytest.raises(error, match="band"):
        infer_stiffness(asym[1], method="closed", band=band)


def test_a_path_is_read_as_a_margin(asym, tmp_path):
    """A str or path argument is loaded (load_margin): the same estimate as its points."""
    kf, xy = asym
    p = tmp_path / "m.csv"
    np.savetxt(p, 300 * xy, delimiter=",", header="x,y", comments="")
    ref = infer_stiffness(300 * xy, method="closed", rebuild=False)
    for arg in (str(p), p):
        est = infer_stiffness(arg, method="closed", rebuild=False)
        assert np.allclose(est.kappa, ref.kappa, rtol=1e-12, atol=0)
