"""Tests of jaxmark.scheme.lattice against slow numpy references (paper eqs 42-50, 80)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxmark  # noqa: F401  (float64)
from jaxmark.scheme import lattice

T_MIN = 0.005


# ---------------------------------------------------------------------------
# numpy references: the definitions taken literally
# ---------------------------------------------------------------------------


def ref_edges_recursive(c, t_min, j_max):
    """d^0 = t_min, d^j = d^{j-1} (1+c)/(1-c) (eq. 42), by iteration."""
    d = [t_min]
    for _ in range(j_max):
        d.append(d[-1] * (1 + c) / (1 - c))
    return np.array(d)


def ref_edge(j, c, t_min):
    return t_min * np.exp(j * (np.log1p(c) - np.log1p(-c)))


def ref_index(z, c, t_min):
    """Cell index by walking j = 0, 1, 2, ... until |z| < d^j (eq. 43)."""
    a = np.abs(np.asarray(z, float))
    c = np.broadcast_to(c, a.shape)
    t_min = np.broadcast_to(t_min, a.shape)
    j = np.zeros(a.shape, np.int64)
    active = a >= t_min
    j[active] = 1
    while True:
        step = active & (a >= ref_edge(j, c, t_min))
        if not step.any():
            return j
        j += step


def ref_quantize(z, c, t_min):
    """Q[z] of eq. 46, element by element."""
    z = np.asarray(z, float)
    j = ref_index(z, c, t_min)
    q = ref_edge(j, c, t_min) * (1 - np.broadcast_to(c, z.shape))
    return np.where(j >= 1, np.sign(z) * q, z)


def random_coeffs(rng, size, lo=-6, hi=3):
    """Both signs, |z| log-uniform in [10^lo, 10^hi]."""
    return rng.choice([-1.0, 1.0], size) * 10.0 ** rng.uniform(lo, hi, size)


# ---------------------------------------------------------------------------


@pytest.mark.parametrize("c", [1e-3, 0.01, 0.1, 0.5, 0.9])
def test_closed_form_index_equals_iteration(c):
    rng = np.random.default_rng(int(c * 1e4))
    z = random_coeffs(rng, 4000)
    got = np.asarray(lattice.lattice_index(z, c, T_MIN))
    want = ref_index(z, c, T_MIN)
    np.testing.assert_array_equal(got, want)
    # the test reaches the deepest cell that |z| <= 1e3 allows
    deepest = int(np.log(1e3 / T_MIN) / (np.log1p(c) - np.log1p(-c))) + 1
    assert got.max() >= 0.95 * deepest and got.min() == 0
    np.testing.assert_allclose(lattice.quantize(z, c, T_MIN), ref_quantize(z, c, T_MIN), rtol=1e-13)


def test_closed_form_with_per_coefficient_strengths_and_thresholds():
    rng = np.random.default_rng(7)
    z = random_coeffs(rng, (50, 169))
    c = rng.uniform(0.001, 0.2, 169)
    t = 10.0 ** rng.uniform(-5, -1, (50, 1))
    np.testing.assert_array_equal(lattice.lattice_index(z, c, t), ref_index(z, c, t))
    np.testing.assert_allclose(lattice.quantize(z, c, t), ref_quantize(z, c, t), rtol=1e-13)


@pytest.mark.parametrize("c", [1e-3, 0.01, 0.3])
def test_recursive_edges_equal_closed_form(c):
    j_max = 3000 if c < 0.1 else 400
    rec = ref_edges_recursive(c, T_MIN, j_max)
    closed = np.asarray(lattice.cell_edge(np.arange(j_max + 1), c, T_MIN))
    assert closed[0] == T_MIN
    np.testing.assert_allclose(closed, rec, rtol=2e-12)


@pytest.mark.parametrize("c", [1e-5, 1e-3, 0.01, 0.2, 0.9])
def test_eq48_lattice_points_are_fixed_points(c):
    L = np.log1p(c) - np.log1p(-c)
    j_max = int((np.log(1e300) - np.log(T_MIN)) / L)
    j = np.unique(np.concatenate([np.arange(1, 3000), np.geomspace(1, j_max, 3000).astype(int)]))
    j = j[j <= j_max]
    assert j.max() == j_max
    q = lattice.lattice_point(j, c, T_MIN)
    assert np.all(np.isfinite(q))
    np.testing.assert_array_equal(lattice.lattice_index(q, c, T_MIN), j)
    np.testing.assert_array_equal(lattice.quantize(q, c, T_MIN), q)  # Q[q^j] = q^j exactly
    np.testing.assert_array_equal(lattice.quantize(-q, c, T_MIN), -q)
    # eq. 47: q^j in P^j, strictly inside
    assert np.all(lattice.cell_edge(j - 1, c, T_MIN) < q)
    assert np.all(q < lattice.cell_edge(j, c, T_MIN))


@pytest.mark.parametrize("c", [1e-3, 0.01, 0.3])
def test_cell_edges_belong_to_the_upper_cell(c):
    j = np.arange(0, 2000 if c < 0.1 else 300)
    d = np.asarray(lattice.cell_edge(j, c, T_MIN))
    below = np.nextafter(d, 0.0)
    np.testing.assert_array_equal(lattice.lattice_index(d, c, T_MIN), j + 1)
    np.testing.assert_array_equal(lattice.lattice_index(below, c, T_MIN), j)
    np.testing.assert_array_equal(
        lattice.quantize(d, c, T_MIN), lattice.lattice_point(j + 1, c, T_MIN)
    )
    qb = np.asarray(lattice.quantize(below, c, T_MIN))
    np.testing.assert_array_equal(qb[1:], lattice.lattice_point(j[1:], c, T_MIN))
    # eq. 45: d^j is the mid-point of [q^j, q^{j+1}]
    q = np.asarray(lattice.lattice_point(np.arange(0, j.size + 1), c, T_MIN))
    np.testing.assert_allclose(d - q[:-1], q[1:] - d, rtol=1e-9 / c)


def test_behaviour_at_t_min():
    c = 0.01
    below = np.nextafter(T_MIN, 0.0)
    assert int(lattice.lattice_index(T_MIN, c, T_MIN)) == 1
    assert int(lattice.lattice_index(below, c, T_MIN)) == 0
    assert float(lattice.quantize(T_MIN, c, T_MIN)) == float(lattice.lattice_point(1, c, T_MIN))
    np.testing.assert_allclose(
        float(lattice.quantize(T_MIN, c, T_MIN)), T_MIN * (1 + c), rtol=1e-15
    )
    assert float(lattice.quantize(-T_MIN, c, T_MIN)) == -float(lattice.lattice_point(1, c, T_MIN))
    assert float(lattice.quantize(below, c, T_MIN)) == below  # identity on P^0
    assert float(lattice.quantize(-below, c, T_MIN)) == -below
    assert float(lattice.quantize(0.0, c, T_MIN)) == 0.0
    wu, moved = lattice.embed_coefficients(jnp.array([T_MIN, below, 0.0]), 0.0, c, T_MIN)
    np.testing.assert_array_equal(moved, [True, False, False])


def test_quantize_gives_the_nearest_lattice_point():
    rng = np.random.default_rng(3)
    c = rng.uniform(0.005, 0.3, 5000)
    z = random_coeffs(rng, 5000, lo=np.log10(T_MIN), hi=3)
    j = np.asarray(lattice.lattice_index(z, c, T_MIN))
    qz = np.abs(np.asarray(lattice.quantize(z, c, T_MIN)))
    for dj in (-1, 1):
        other = np.asarray(lattice.lattice_point(np.maximum(j + dj, 0), c, T_MIN))
        assert np.all(np.abs(np.abs(z) - qz) <= np.abs(np.abs(z) - other) * (1 + 1e-12))
    assert np.all(np.sign(lattice.quantize(z, c, T_MIN)) == np.sign(z))


def test_non_finite_inputs():
    z = jnp.array([jnp.inf, -jnp.inf, jnp.nan, 1.0])
    np.testing.assert_array_equal(lattice.lattice_index(z, 0.01, T_MIN)[:3], [-1, -1, -1])
    q = np.asarray(lattice.quantize(z, 0.01, T_MIN))
    assert q[0] == np.inf and q[1] == -np.inf and np.isnan(q[2]) and q[3] != 1.0


def _embed_case(seed, shape=(7, 169)):
    rng = np.random.default_rng(seed)
    u = random_coeffs(rng, shape)
    w = rng.uniform(-1, 1, shape)
    c = rng.uniform(0.001, 0.1, shape[-1])
    return u, w, c


@pytest.mark.parametrize("seed", [0, 1])
def test_eq49_eq50_embedding_lands_on_the_lattice(seed):
    u, w, c = _embed_case(seed)
    wu, moved = lattice.embed_coefficients(u, w, c, T_MIN)
    wu, moved = np.asarray(wu), np.asarray(moved)
    s = 1 - c * w
    x = u * s
    np.testing.assert_array_equal(moved, np.abs(x) >= T_MIN)
    assert 0.2 < moved.mean() < 0.9
    # eq. 49 against the reference quantiser
    np.testing.assert_allclose(wu, ref_quantize(x, c, T_MIN) / s, rtol=1e-13)
    # eq. 50: wu (1 - c w) is a lattice point (to the round-off of (q / s) * s) ...
    qx = np.asarray(lattice.quantize(x, c, T_MIN))
    np.testing.assert_allclose(wu * s, qx, rtol=4e-16, atol=0)
    j = np.asarray(lattice.lattice_index(x, c, T_MIN))
    np.testing.assert_array_equal(
        np.asarray(lattice.lattice_index(wu * s, c, T_MIN))[moved], j[moved]
    )
    # ... and re-quantising is a fixed point, bit for bit
    np.testing.assert_array_equal(np.asarray(lattice.quantize(wu * s, c, T_MIN))[moved], qx[moved])
    np.testing.assert_array_equal(lattice.quantize(qx, c, T_MIN), qx)
    # coefficients below the threshold are left alone (up to (u s)/s round-off)
    np.testing.assert_allclose(wu[~moved], u[~moved], rtol=3e-16, atol=0)


@pytest.mark.parametrize("seed", [2, 3])
def test_eq80_multiplicative_bound(seed):
    u, w, c = _embed_case(seed)
    wu, moved = lattice.embed_coefficients(u, w, c, T_MIN)
    wu, moved = np.asarray(wu), np.asarray(moved)
    bound = np.abs(wu * c) / np.abs(1 - c)
    diff = u - wu
    assert np.all(np.abs(diff[moved]) < bound[moved])
    # the bound is attained in relative terms: some |u - wu| come close to it
    assert np.max(np.abs(diff[moved]) / bound[moved]) > 0.95
    assert np.all(np.abs(diff[~moved]) <= bound[~moved] + 1e-300)


def test_embed_mask_leaves_unused_slots_untouched():
    u, w, c = _embed_case(5, shape=(3, 16))
    u[:, 0] = 10.0  # a DC coefficient well above t_min
    mask = np.zeros(16, bool)
    mask[[2, 4, 6]] = True
    wu, moved = lattice.embed_coefficients(u, w * mask, c, T_MIN, mask=mask)
    np.testing.assert_array_equal(np.asarray(wu)[:, ~mask], u[:, ~mask])
    assert not np.asarray(moved)[:, ~mask].any()
    wu_all, _ = lattice.embed_coefficients(u, w * mask, c, T_MIN)
    assert np.asarray(wu_all)[0, 0] != 10.0  # without the mask the DC would be quantised


def test_jit_vmap_compatible():
    u, w, c = _embed_case(9, shape=(4, 25))
    f = jax.jit(jax.vmap(lambda uu, ww: lattice.embed_coefficients(uu, ww, c, T_MIN)[0]))
    # inside another jit XLA may fold log(t_min) etc. at compile time: 1-ulp differences
    np.testing.assert_allclose(f(u, w), lattice.embed_coefficients(u, w, c, T_MIN)[0], rtol=1e-15)
    assert lattice.quantize(u, c, T_MIN).dtype == jnp.float64
    assert lattice.lattice_index(u, c, T_MIN).dtype == jnp.int64
