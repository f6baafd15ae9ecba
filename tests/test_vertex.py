"""Tests of the hybrid vertex model (wingopt.vertex) on small tissues."""

import dataclasses

import numpy as np
import pytest

from wingopt import profiles
from wingopt.vertex import (
    Energy,
    VertexParameters,
    build_tissue,
    check_gradient,
    elastica_outline,
    find_short_edges,
    free_mask,
    margin_stiffness,
    relax_dynamics,
    relax_ipopt,
    semicircle_outline,
    t1_eligible_edges,
    t1_transition,
)


@pytest.fixture(scope="module")
def small():
    return build_tissue(elastica_outline(90), cells=60, seed=3, lloyd_iterations=15)


def _scale(t, force=1.0):
    m = t.positions[t.margin]
    return force * np.sum(np.linalg.norm(np.diff(m, axis=0), axis=1)) * (t.margin.size - 1)


def test_tissue_is_valid_and_fills_outline(small):
    info = small.validate()
    assert info["n_faces"] == 60 and info["euler"] == 1
    a = small.areas()
    assert a.min() > 0.3 and a.max() < 2.5  # no giant or degenerate cells
    assert abs(a.sum() - 60.0) < 0.05 * 60  # chords cut the curved outline slightly
    # margin from the s = 0 hinge (left) to the s = 1 hinge, both on y = 0
    m = small.positions[small.margin]
    assert m[0, 1] == 0 and m[-1, 1] == 0 and m[0, 0] < m[-1, 0]
    assert np.all(m[1:-1, 1] > 0)


def test_boundary_vertices_lie_on_outline():
    c = semicircle_outline(400)
    t = build_tissue(c, cells=80, seed=1, lloyd_iterations=10)
    loop = t.boundary_loop()
    r = np.linalg.norm(
        t.positions[loop]
        - t.positions[t.margin[0]] * [1, 0]
        - [np.ptp(t.positions[t.margin, 0]) / 2, 0],
        axis=1,
    )
    on_margin = ~t.proximal[loop]
    R = np.ptp(t.positions[t.margin, 0]) / 2
    assert np.allclose(r[on_margin], R, rtol=2e-4)  # on the polygonal outline (400 points)
    assert np.all(t.positions[t.proximal, 1] == 0)


@pytest.mark.parametrize("part", ["tissue", "margin", "total"])
def test_gradient_matches_finite_differences(small, part):
    rng = np.random.default_rng(0)
    k = margin_stiffness(small, lambda s: 1.0 + np.sin(5 * s) ** 2, scale=3.0)
    e = Energy(small, VertexParameters(), k)
    p = small.positions + 0.05 * rng.standard_normal(small.positions.shape)
    fun = {"tissue": e.tissue_energy, "margin": e.margin_energy, "total": e}[part]
    scale = np.abs(fun(p)[1]).max()
    assert check_gradient(fun, p, step=1e-6) < 1e-6 * max(scale, 1.0)


def test_casadi_energy_matches_numpy(small):
    import casadi as ca

    k = margin_stiffness(small, profiles.fig5_shifted(), scale=_scale(small))
    e = Energy(small, VertexParameters(contractility=0.05, line_tension=0.1), k)
    p = small.positions * 0.9
    mask = free_mask(small)
    x = ca.SX.sym("x", int(mask.sum()))
    f = ca.Function("f", [x], [e.casadi_energy(x, p, mask)])
    assert float(f(p.ravel()[mask.ravel()])) == pytest.approx(e.energy(p), rel=1e-12)


def test_margin_stiffness_assignment(small):
    m = small.margin.size
    k = margin_stiffness(small, [1.0, 3.0])  # two samples: linear interpolation by numbering
    assert np.allclose(k, np.linspace(1.0, 3.0, m))
    k2 = margin_stiffness(small, lambda s: 1 + 2 * s, assignment="arclength")
    assert k2[0] == pytest.approx(1.0) and k2[-1] == pytest.approx(3.0)
    with pytest.raises(ValueError, match="assignment"):
        margin_stiffness(small, 1.0, assignment="length")
    with pytest.raises(ValueError, match="kappa"):
        Energy(small, VertexParameters(), np.ones(m + 1))
    with pytest.raises(ValueError, match="margin_curve"):
        build_tissue(np.array([[0, 0], [1, 1], [2, 0.5]]), cells=10)
    with pytest.raises(TypeError, match="cells"):
        build_tissue(cells=10.5)
    with pytest.raises(ValueError, match="line_tension"):
        VertexParameters(line_tension=np.nan)


def test_energy_decreases_along_dynamics(small):
    k = margin_stiffness(small, profiles.fig5_symmetric(), scale=_scale(small))
    res = relax_dynamics(
        small, None, k, t1_length=0.05, tol=1e-3, max_steps=3000, record_every=1, progress=False
    )
    E = np.array(res.history["energy"])
    t1 = np.array(res.history["t1"])
    same_topology = np.diff(t1) == 0
    assert np.all(np.diff(E)[same_topology] <= 1e-10 * abs(E[0]))
    assert E[-1] < E[0]
    assert res.max_force < res.history["max_force"][0]
    assert np.all(res.tissue.positions[res.tissue.proximal, 1] == 0)
    res.tissue.validate()


def test_ipopt_reaches_equilibrium_and_keeps_constraints(small):
    k = margin_stiffness(small, profiles.fig5_shifted(), scale=_scale(small))
    res = relax_ipopt(small, None, k, tol=1e-7, progress=False)
    assert res.success, res.message
    assert res.max_force < 1e-7
    e = Energy(res.tissue, VertexParameters(), k)
    g = e(res.tissue.positions)[1]
    g[res.tissue.proximal, 1] = 0
    assert np.abs(g).max() < 1e-7
    assert np.all(res.tissue.positions[res.tissue.proximal, 1] == 0)
    # the dynamics started from the IPOPT equilibrium is already converged
    d = relax_dynamics(res.tissue, None, k, tol=1e-6, max_steps=10, progress=False)
    assert d.success


def test_relax_result_reports_its_stop_as_an_enum(small):
    from wingopt.results.status import RelaxStop, SolverStatus, Status

    short = relax_dynamics(small, tol=1e-12, max_steps=5, t1_length=0.0, progress=False)
    assert short.stop is RelaxStop.MAX_STEPS and short.status is Status.NOT_CONVERGED
    assert not short.success and "max_steps" in short.message
    with pytest.warns(DeprecationWarning, match="RelaxResult.stop"):
        assert short.reason == "max_steps"
    quasi = relax_ipopt(small, tol=1e-6, progress=False)
    assert quasi.stop is RelaxStop.CONVERGED and quasi.success and quasi.status is Status.SUCCESS
    assert all(isinstance(st, SolverStatus) for st in quasi.history["ipopt_status"])
    with pytest.raises(TypeError, match="stop"):
        dataclasses.replace(quasi, stop="converged")


def test_t1_transitions_keep_mesh_and_margin_valid():
    t = build_tissue(cells=120, seed=5, lloyd_iterations=10)
    margin0 = t.margin.copy()
    prox0 = t.proximal.copy()
    chi0 = t.euler_characteristic()
    eligible = t1_eligible_edges(t)
    bnd = set(np.nonzero(prox0)[0]) | set(margin0)
    assert not any(int(a) in bnd or int(b) in bnd for a, b in eligible)
    rng = np.random.default_rng(2)
    done = 0
    for _ in range(40):
        e = t1_eligible_edges(t)
        a, b = e[rng.integers(e.shape[0])]
        # shrink the edge, then flip it
        p = t.positions.copy()
        mid = 0.5 * (p[a] + p[b])
        p[a] = mid + 0.01 * (p[a] - mid)
        p[b] = mid + 0.01 * (p[b] - mid)
        t = t1_transition(t.with_positions(p), (a, b), 0.05)
        done += 1
        e_all, counts = t.edges()
        assert counts.max() <= 2
        assert t.euler_characteristic() == chi0 == 1
        assert np.all(t.areas() > 0)
        assert np.array_equal(t.margin, margin0) and np.array_equal(t.proximal, prox0)
        t.validate()  # margin is still a contiguous boundary path from hinge to hinge
    assert done == 40
    # T1s are refused next to the boundary, so the margin numbering cannot change
    m = t.margin
    src, dst, _ = t.half_edges
    touching = [
        (int(u), int(v))
        for u, v in zip(src, dst)
        if (u == m[5]) != (v == m[5]) and not (t.proximal[u] or t.proximal[v])
    ]
    with pytest.raises(ValueError):
        t1_transition(t, touching[0], 0.05)


def test_relaxation_with_t1s_keeps_mesh_valid():
    t = build_tissue(elastica_outline(90), cells=150, seed=0, lloyd_iterations=20)
    k = margin_stiffness(
        t, 0.062, scale=_scale(t, force=2.5)
    )  # stiff margin: forces rearrangements
    res = relax_ipopt(t, None, k, tol=1e-6, progress=False)
    assert res.n_t1 > 0
    assert res.success, res.message
    info = res.tissue.validate()
    assert info["euler"] == 1 and info["min_area"] > 0
    assert np.array_equal(res.tissue.margin, t.margin)
    assert len(find_short_edges(res.tissue, 0.05)) == 0
    assert np.all(res.tissue.positions[res.tissue.proximal, 1] == 0)


def test_fig10_small_facts():
    from problems.fig10_hybrid import run

    r = run(cells=150, lloyd_iterations=20, compare_pure=True, progress=False)
    assert all(c["success"] for c in r["cases"])
    # the hybrid keeps the essential feature of the margin model: at the same chord the
    # pure-margin shape (an independent solver) lies within 5% of the margin length
    for c in r["cases"]:
        assert c["pure_shape"] is not None, c["pure_status"]
        assert c["pure_distance"][0] < 0.05
    # (b) differs from (a) in the distal region (by > 5% of the margin length)
    assert r["distal_change"][0] > 0.05
    # (c) has a posterior bulge; (a) and (b) do not
    b = r["bulge_index"]
    assert b["c"] > 1.0
    assert b["a"] < 1.0 and b["b"] < 1.0
