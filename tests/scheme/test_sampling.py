"""Face-quadrature sampling against a direct quadrature of the same function."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.spatial import Delaunay

from jaxmark.scheme.charts import Chart
from jaxmark.scheme.sampling import (
    RULE_POINTS,
    RULE_WEIGHTS,
    analysed_indices,
    jacobian,
    patch_map,
    taper,
)
from jaxmark.spheroidal.legendre import real_harmonics

L = 1.0
N_MAX = 6


def _disc(h=0.02, radius=1.08, seed=0):
    rng = np.random.default_rng(seed)
    g = np.arange(-radius, radius + h, h)
    x, y = np.meshgrid(g, g)
    p = np.stack([x.ravel(), y.ravel()], 1) + rng.uniform(-0.2, 0.2, (x.size, 2)) * h
    p = p[np.hypot(p[:, 0], p[:, 1]) < radius]
    tri = Delaunay(p)
    return p, tri.simplices.astype(np.int64)


def _chart(p, f):
    l = np.hypot(p[:, 0], p[:, 1])
    faces = np.flatnonzero(l[f].min(axis=1) < L)
    return Chart(centre=np.zeros(3), radius=L, faces=faces, xy=p, l=l)


def _u(x, y):
    return 0.4 + 0.1 * x - 0.07 * y + 0.05 * x * y + 0.03 * x**2 - 0.02 * np.cos(3 * y)


def _direct(width):
    """(1/2pi) * integral over the hemisphere of tau (u - u_bar) e_nm, fine GL grid."""
    t, wt = np.polynomial.legendre.leggauss(400)
    phi = 0.25 * np.pi * (t + 1)  # (0, pi/2)
    wphi = 0.25 * np.pi * wt * np.cos(phi)
    lam = np.linspace(0, 2 * np.pi, 512, endpoint=False)
    P, LAM = np.meshgrid(phi, lam, indexing="ij")
    w = wphi[:, None] * (2 * np.pi / 512) * np.ones_like(LAM)
    l = L * (1 - 2 * P / np.pi)
    tau = taper(l, L, width)
    u = _u(l * np.cos(LAM), l * np.sin(LAM))
    ubar = (w * tau * u).sum() / (w * tau).sum()
    e = np.asarray(real_harmonics(LAM.ravel(), P.ravel(), N_MAX))
    g = (w * tau * (u - ubar)).ravel()
    return (g @ e) / (2 * np.pi)


def test_face_quadrature_matches_direct_integral():
    p, f = _disc()
    chart = _chart(p, f)
    pm = patch_map(chart, f, sp.identity(len(p), format="csr"), N_MAX, 0.2)
    coeffs = pm.matrix @ _u(p[pm.columns, 0], p[pm.columns, 1])
    ref = _direct(0.2)[analysed_indices(N_MAX)]
    # Piecewise-linear interpolation on h = 0.02 faces: error O(h^2) of the function's scale.
    assert np.max(np.abs(coeffs - ref)) < 2e-4 * np.max(np.abs(ref))
    assert np.max(np.abs(ref)) > 1e-2


def test_constant_function_has_no_coefficients():
    p, f = _disc(h=0.05)
    pm = patch_map(_chart(p, f), f, sp.identity(len(p), format="csr"), N_MAX, 0.1)
    np.testing.assert_allclose(pm.matrix @ np.full(len(pm.columns), 0.7), 0, atol=1e-14)
    assert pm.matrix.shape == (len(analysed_indices(N_MAX)), len(pm.columns))


def test_rule_is_degree_five():
    # Integrate monomials x^a y^b, a + b <= 5, over the unit right triangle exactly.
    from math import factorial

    x, y = RULE_POINTS[:, 1], RULE_POINTS[:, 2]
    for a in range(6):
        for b in range(6 - a):
            exact = factorial(a) * factorial(b) / factorial(a + b + 2)
            assert 0.5 * RULE_WEIGHTS @ (x**a * y**b) == pytest.approx(exact, rel=1e-13)


def test_jacobian_and_taper():
    l = np.array([0.0, 1e-12, 0.3, 0.95, 1.0, 1.2])
    j = jacobian(l, 1.0)
    assert j[0] == pytest.approx(np.pi**2 / 4)
    assert j[2] == pytest.approx(0.5 * np.pi * np.sin(0.15 * np.pi) / 0.3)
    t = taper(l, 1.0, 0.1)
    np.testing.assert_allclose(t[[0, 2]], 1.0)
    assert t[3] == pytest.approx(0.5)
    np.testing.assert_allclose(t[[4, 5]], 0.0, atol=1e-30)


@pytest.mark.parametrize("n_max", [1, 5, 12, 20])
def test_analysed_basis_matches_real_harmonics(n_max):
    from jaxmark.scheme.sampling import analysed_basis

    rng = np.random.default_rng(n_max)
    lam = rng.uniform(0, 2 * np.pi, 500)
    phi = rng.uniform(0, 0.5 * np.pi, 500)
    phi[:3] = [0.0, 0.5 * np.pi, 0.5 * np.pi - 1e-9]
    full = np.asarray(real_harmonics(lam, phi, n_max))[:, analysed_indices(n_max)]
    np.testing.assert_allclose(np.asarray(analysed_basis(lam, phi, n_max)), full, atol=1e-12)


@pytest.mark.parametrize("holes", [False, True])
def test_fused_patch_map_matches_reference_on_a_mesh(holes):
    """The fused corner-moment kernel against the per-point reference, on real charts
    of a procedural mesh (with holes: fan-filled, so the lift is not the identity)."""
    import jaxmark
    from jaxmark.mesh.procedural import bumpy_blob
    from jaxmark.scheme.analysis import Analyzer
    from jaxmark.scheme.layout import draw_candidates
    from jaxmark.scheme.sampling import patch_map_reference

    v, f = bumpy_blob(4)
    if holes:  # drop the faces around two vertices: two holes
        f = f[~np.isin(f, [0, 500]).any(axis=1)]
    params = jaxmark.Params(n_patches=3, n_high=8)
    an = Analyzer(len(v), f, params)
    x = v[an.vertices]
    pr = an.prepare(x)
    cand = draw_candidates(jaxmark.key_streams("k"), params.n_candidates, 0.6, 0.9)
    unit = np.sqrt(pr.areas.sum() / (np.pi * params.n_patches))
    _, charts = an._place(pr, cand, unit)
    assert len(charts) == 3
    if holes:
        assert an.fill.n_vertices > len(an.vertices)
    for chart in charts:
        fast = patch_map(chart, an.fill.faces, an.fill.lift, params.n_high, params.taper)
        ref = patch_map_reference(chart, an.fill.faces, an.fill.lift, params.n_high, params.taper)
        assert np.array_equal(fast.columns, ref.columns)
        scale = np.abs(ref.matrix).max()
        assert scale > 0
        np.testing.assert_allclose(fast.matrix, ref.matrix, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("n_max", [1, 2, 5, 12, 16])
def test_factorized_basis_matches_recursion(n_max):
    """e_nm = Q_nk(t) s^k trig(k lam) with Q_nk from the fitted shifted-Legendre
    table, against the (n, m) recursion, up to the poles of phi."""
    import jax.numpy as jnp

    from jaxmark.scheme.sampling import (
        analysed_basis,
        basis_columns,
        basis_point,
        factor_tables,
        shifted_legendre,
    )

    coef, trig_col = factor_tables(n_max)
    rng = np.random.default_rng(n_max)
    lam = rng.uniform(0, 2 * np.pi, 400)
    phi = rng.uniform(0, 0.5 * np.pi, 400)
    phi[:3] = [0.0, 0.5 * np.pi, 0.5 * np.pi - 1e-9]
    t, s = np.sin(phi), np.cos(phi)
    g = [np.ones_like(s)]
    for k in range(1, n_max + 1):
        g += [s**k * np.cos(k * lam), s**k * np.sin(k * lam)]
    g = np.stack(g, 1)
    pj = np.asarray(shifted_legendre(jnp.asarray(2 * t * t - 1), coef.shape[0]))
    ref = np.asarray(analysed_basis(jnp.asarray(lam), jnp.asarray(phi), n_max))
    # Relative to the largest value (about sqrt(2 n_max + 1) and more for the sectoral terms).
    scale = np.abs(ref).max()
    np.testing.assert_allclose((pj @ coef) * g[:, trig_col], ref, rtol=0, atol=3e-13 * scale)
    # The quadratures' own path: the chart point q = l (cos lam, sin lam) with
    # x = pi/2 - phi (l = x here, any radius), through basis_point and basis_columns.
    x = 0.5 * np.pi - phi
    q = np.stack([x * np.cos(lam), x * np.sin(lam)], 1)
    q[0] = 0.0  # the pole phi = 0 ... l = pi/2; the centre (l = 0) too
    x[0] = 0.0
    lam0, phi0 = np.r_[0.0, lam[1:]], np.r_[0.5 * np.pi, phi[1:]]
    ref0 = np.asarray(analysed_basis(jnp.asarray(lam0), jnp.asarray(phi0), n_max))
    pj2, g2 = (
        np.asarray(a)
        for a in basis_columns(
            *basis_point(jnp.asarray(q), jnp.asarray(x), jnp.asarray(x)), coef.shape[0], n_max
        )
    )
    np.testing.assert_allclose((pj2 @ coef) * g2[:, trig_col], ref0, rtol=0, atol=3e-13 * scale)


@pytest.mark.parametrize("holes", [False, True])
def test_reduced_coefficients_match_patch_map(holes):
    """The detector's reduced quadrature (no B) gives B @ u, on real charts."""
    import jaxmark
    from jaxmark.mesh.procedural import bumpy_blob
    from jaxmark.scheme.analysis import Analyzer
    from jaxmark.scheme.sampling import patch_coefficients

    v, f = bumpy_blob(4)
    if holes:
        f = f[~np.isin(f, [0, 500]).any(axis=1)]
    params = jaxmark.Params(n_patches=3, n_high=8)
    an = Analyzer(len(v), f, params)
    x = v[an.vertices]
    a = an.analyze(x, jaxmark.key_streams("k"))
    u = a.jacobi[2]
    u_filled = an.fill.lift @ u
    for chart, pm in zip(a.charts, a.maps, strict=True):
        via_b = pm.matrix @ u[pm.columns]
        direct = patch_coefficients(chart, an.fill.faces, u_filled, params.n_high, params.taper)
        assert np.abs(via_b).max() > 1e-3
        np.testing.assert_allclose(direct, via_b, rtol=0, atol=1e-12 * np.abs(via_b).max())
    # Without maps: the same coefficients, bit for bit, and no B.
    b = an.analyze(x, jaxmark.key_streams("k"), with_maps=False)
    assert b.maps is None
    assert np.array_equal(b.coeffs, a.coeffs)
    assert np.array_equal(b.patch_ids, a.patch_ids)
    assert an.with_maps(b).maps[0].matrix.shape == a.maps[0].matrix.shape
