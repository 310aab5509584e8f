"""Jacobi ellipsoidal coordinates (eqs 5-10): round trips, special sets, derivatives."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.test_util import check_grads

import jaxmark  # noqa: F401  (float64)
from jaxmark.spheroidal import cartesian_to_jacobi, du_direction, jacobi_to_cartesian

TWO_PI = 2.0 * np.pi
N_PAD = 4096  # every call below is padded to this many points: one XLA compilation each


def c2j(p, eps):
    """cartesian_to_jacobi on (n, 3) points, n <= N_PAD, through one padded shape."""
    p = np.asarray(p, dtype=np.float64)
    n = p.shape[0]
    buf = np.ones((N_PAD, 3))
    buf[:n] = p
    lam, phi, u = cartesian_to_jacobi(buf, eps)
    return np.asarray(lam)[:n], np.asarray(phi)[:n], np.asarray(u)[:n]


def j2c(lam, phi, u, eps):
    """jacobi_to_cartesian on (n,) coordinates through the same padded shape."""
    lam, phi, u = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (lam, phi, u)))
    n = lam.shape[0]
    bufs = [np.ones(N_PAD) for _ in range(3)]
    for b, a in zip(bufs, (lam, phi, u), strict=True):
        b[:n] = a
    return np.asarray(jacobi_to_cartesian(*bufs, eps))[:n]


def _roundtrip_error(p, eps):
    lam, phi, u = c2j(p, eps)
    q = j2c(lam, phi, u, eps)
    # The scale of the problem is max(|p|, eps): phi near +-pi/2 carries rho / eps, so x and y
    # of a point much closer to the origin than eps are only resolved to ~1e-16 eps.
    scale = np.maximum(np.linalg.norm(p, axis=-1), eps)
    return np.max(np.abs(q - p).max(axis=-1) / scale), (lam, phi, u)


def _check_ranges(lam, phi, u):
    lam, phi, u = map(np.asarray, (lam, phi, u))
    assert np.all((lam >= 0.0) & (lam < TWO_PI))
    assert np.all(np.abs(phi) <= np.pi / 2)
    assert np.all(u >= 0.0)


@pytest.mark.parametrize("eps", [1e-3, 1.0, 50.0])
@pytest.mark.parametrize("scale", [1e-9, 1e-3, 0.5, 1.0, 2.0, 1e3, 1e9])
def test_roundtrip_random_points(eps, scale):
    rng = np.random.default_rng(int(np.log10(scale) * 10 + 100 + eps))
    p = rng.normal(size=(4000, 3)) * scale * eps
    err, coords = _roundtrip_error(p, eps)
    assert err < 1e-12
    _check_ranges(*coords)


def test_roundtrip_inside_and_outside_the_spheroid():
    eps, b = 2.0, 1.0
    alpha = np.sqrt(b * b + eps * eps)
    rng = np.random.default_rng(3)
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    radius = rng.uniform(0.05, 3.0, size=(4000, 1))
    p = d * radius * np.array([alpha, alpha, b])  # radius < 1: inside, > 1: outside
    err, (lam, phi, u) = _roundtrip_error(p, eps)
    assert err < 1e-12
    inside = radius[:, 0] < 1.0
    assert np.all(np.asarray(u)[inside] < b) and np.all(np.asarray(u)[~inside] > b)


def test_on_the_reference_spheroid_u_is_b():
    eps, b = 0.75, 0.4
    rng = np.random.default_rng(4)
    lam = rng.uniform(0, TWO_PI, 500)
    phi = rng.uniform(-np.pi / 2, np.pi / 2, 500)
    p = j2c(lam, phi, b, eps)
    alpha2 = b * b + eps * eps
    p_np = p
    np.testing.assert_allclose(
        (p_np[:, 0] ** 2 + p_np[:, 1] ** 2) / alpha2 + p_np[:, 2] ** 2 / b**2, 1.0, atol=1e-14
    )  # eq. 1
    lam2, phi2, u2 = c2j(p, eps)
    np.testing.assert_allclose(u2, b, rtol=1e-13)
    np.testing.assert_allclose(phi2, phi, atol=1e-13)
    dl = np.angle(np.exp(1j * (np.asarray(lam2) - lam)))
    assert np.max(np.abs(dl)) < 1e-13


def test_jacobi_cartesian_jacobi_roundtrip():
    eps = 1.3
    rng = np.random.default_rng(5)
    lam = rng.uniform(0, TWO_PI, 3000)
    phi = rng.uniform(-np.pi / 2 + 1e-6, np.pi / 2 - 1e-6, 3000)
    u = eps * 10.0 ** rng.uniform(-1, 2, 3000)
    lam2, phi2, u2 = c2j(j2c(lam, phi, u, eps), eps)
    assert np.max(np.abs(np.asarray(u2) - u) / np.maximum(u, eps)) < 1e-12
    assert np.max(np.abs(np.asarray(phi2) - phi)) < 1e-12
    dl = np.angle(np.exp(1j * (np.asarray(lam2) - lam)))
    assert np.max(np.abs(dl)) < 1e-12


def test_equatorial_plane_off_the_focal_disc():
    eps = 1.0
    rho = np.array([1.0 + 1e-12, 1.0 + 1e-6, 1.5, 10.0, 1e6])
    lam0 = np.linspace(0.1, 6.0, rho.size)
    p = np.stack([rho * np.cos(lam0), rho * np.sin(lam0), np.zeros_like(rho)], axis=-1)
    lam, phi, u = c2j(p, eps)
    assert np.all(np.asarray(phi) == 0.0)
    np.testing.assert_allclose(u, np.sqrt((rho - eps) * (rho + eps)), rtol=1e-9)
    np.testing.assert_allclose(lam, lam0, atol=1e-14)
    err, _ = _roundtrip_error(p, eps)
    assert err < 1e-12


@pytest.mark.parametrize("zsign", [0.0, -0.0])
def test_on_the_focal_disc_phi_is_nonnegative(zsign):
    eps = 2.0
    rho = np.array([0.0, 1e-9, 0.3, 1.0, 1.9, 2.0 - 1e-9])
    lam0 = np.linspace(0.0, 5.0, rho.size)
    p = np.stack([rho * np.cos(lam0), rho * np.sin(lam0), np.full_like(rho, zsign)], axis=-1)
    lam, phi, u = c2j(p, eps)
    assert np.all(np.asarray(u) == 0.0)
    np.testing.assert_allclose(phi, np.arccos(rho / eps), atol=1e-13)
    assert np.all(np.asarray(phi) >= 0.0)
    err, _ = _roundtrip_error(p, eps)
    assert err < 1e-12


def test_focal_circle():
    eps = 1.0
    p = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    lam, phi, u = c2j(p, eps)
    np.testing.assert_array_equal(np.asarray(u), 0.0)
    np.testing.assert_array_equal(np.asarray(phi), 0.0)
    np.testing.assert_allclose(lam, [0.0, 1.5 * np.pi])


@pytest.mark.parametrize("z", [1e-15, -1e-15, 1e-9, -1e-6, 1e-3])
def test_near_the_focal_disc(z):
    eps = 1.0
    rho = np.array([0.0, 0.2, 0.7, 0.999, 1.001, 3.0])
    p = np.stack([rho, np.zeros_like(rho), np.full_like(rho, z)], axis=-1)
    err, (lam, phi, u) = _roundtrip_error(p, eps)
    assert err < 1e-12
    assert np.all(np.sign(np.asarray(phi)) == np.sign(z))
    inner = rho < 0.9
    # the disc is the limit u -> 0 with phi -> sgn(z) arccos(rho / eps)
    np.testing.assert_allclose(
        np.asarray(phi)[inner], np.sign(z) * np.arccos(rho[inner]), atol=10 * abs(z) + 1e-15
    )
    np.testing.assert_allclose(
        np.asarray(u)[inner], abs(z) / np.sqrt(1 - rho[inner] ** 2), rtol=max(z * z * 10, 1e-14)
    )


@pytest.mark.parametrize("rho", [0.0, 1e-300, 1e-12, 1e-6])
def test_near_the_z_axis(rho):
    eps = 1.0
    z = np.array([-5.0, -1.0, -0.3, 1e-7, 0.5, 1.0, 7.0])
    p = np.stack([np.full_like(z, rho), np.full_like(z, -rho), z], axis=-1)
    err, (lam, phi, u) = _roundtrip_error(p, eps)
    assert err < 1e-12
    _check_ranges(lam, phi, u)
    np.testing.assert_allclose(u, np.abs(z), rtol=1e-12)
    np.testing.assert_allclose(np.abs(np.asarray(phi)), np.pi / 2, atol=2 * rho + 1e-15)


def test_longitude_range_edges():
    eps = 1.0
    p = np.array([[1.0, -1e-300, 0.5], [1.0, -1e-17, 0.5], [1.0, 0.0, 0.5], [-1.0, -0.0, 0.0]])
    lam, phi, u = c2j(p, eps)
    _check_ranges(lam, phi, u)
    assert np.asarray(lam)[2] == 0.0


def test_batch_shapes_and_broadcast_eps():
    rng = np.random.default_rng(6)
    p = rng.normal(size=(4, 5, 3))
    eps = np.array([0.5, 1.0, 2.0, 4.0])[:, None]
    lam, phi, u = cartesian_to_jacobi(p, eps)
    assert lam.shape == phi.shape == u.shape == (4, 5)
    q = jacobi_to_cartesian(lam, phi, u, eps)
    assert q.shape == (4, 5, 3)
    np.testing.assert_allclose(q, p, atol=1e-13)
    assert q.dtype == jnp.float64


def test_du_direction_against_finite_differences_and_jacfwd():
    eps = 1.7
    rng = np.random.default_rng(7)
    lam = rng.uniform(0, TWO_PI, 50)
    phi = rng.uniform(-1.5, 1.5, 50)
    u = rng.uniform(0.05, 5.0, 50)
    d = np.asarray(du_direction(lam, phi, u, eps))
    h = 1e-6
    fd = (j2c(lam, phi, u + h, eps) - j2c(lam, phi, u - h, eps)) / (2 * h)
    np.testing.assert_allclose(d, fd, atol=1e-9)
    jf = jax.jit(jax.vmap(jax.jacfwd(lambda uu, a, b: jacobi_to_cartesian(a, b, uu, eps))))(
        jnp.asarray(u), jnp.asarray(lam), jnp.asarray(phi)
    )
    np.testing.assert_allclose(d, jf, atol=1e-14)


def test_du_direction_is_normal_to_the_spheroid_u_const():
    # d xyz/du is orthogonal to d xyz/dlam and d xyz/dphi (the coordinates are orthogonal)
    eps = 0.9
    rng = np.random.default_rng(8)
    lam = jnp.asarray(rng.uniform(0, TWO_PI, 50))
    phi = jnp.asarray(rng.uniform(-1.4, 1.4, 50))
    u = jnp.asarray(rng.uniform(0.1, 3.0, 50))
    d = du_direction(lam, phi, u, eps)
    jl = jax.jit(jax.vmap(jax.jacfwd(lambda a, b, c: jacobi_to_cartesian(a, b, c, eps))))(
        lam, phi, u
    )
    jp = jax.jit(jax.vmap(jax.jacfwd(lambda b, a, c: jacobi_to_cartesian(a, b, c, eps))))(
        phi, lam, u
    )
    assert np.max(np.abs(np.sum(d * jl, -1))) < 1e-13
    assert np.max(np.abs(np.sum(d * jp, -1))) < 1e-13


def test_grad_of_u_matches_finite_differences():
    eps = 1.2
    rng = np.random.default_rng(9)
    # generic points inside (A < 0) and outside (A > 0) the focal sphere, and z = 0 off the disc
    pts = np.concatenate([rng.normal(size=(20, 3)) * 0.5, rng.normal(size=(20, 3)) * 3.0])
    pts = np.concatenate([pts, [[2.0, 0.5, 0.0], [0.3, -2.0, 0.0]]])

    def u_of(p):
        return cartesian_to_jacobi(p, eps)[2]

    g = np.asarray(jax.jit(jax.vmap(jax.grad(u_of)))(jnp.asarray(pts)))
    assert np.all(np.isfinite(g))
    h = 1e-6
    fd = np.stack(
        [(c2j(pts + h * e, eps)[2] - c2j(pts - h * e, eps)[2]) / (2 * h) for e in np.eye(3)],
        axis=-1,
    )
    np.testing.assert_allclose(g, fd, atol=1e-8)


def test_check_grads_cartesian_to_jacobi():
    eps = 1.1
    rng = np.random.default_rng(10)
    pts = jnp.asarray(np.concatenate([rng.normal(size=(6, 3)) * 0.4, rng.normal(size=(6, 3)) * 4]))

    @jax.jit  # one compilation per transformation instead of one per eager op
    def f(p):
        lam, phi, u = cartesian_to_jacobi(p, eps)
        return jnp.stack([jnp.cos(lam), phi, u], axis=-1)

    check_grads(f, (pts,), order=1, modes=("fwd", "rev"))
    # (the derivatives of jacobi_to_cartesian are checked through du_direction above)


def test_bucket_sizes():
    from jaxmark.spheroidal.coordinates import _MIN_BUCKET, _SPLIT_MIN, bucket_size

    for n in [1, 2, 3, 1000, 1024, 1025, 8193, _SPLIT_MIN - 2, _SPLIT_MIN - 1, _SPLIT_MIN,
              _SPLIT_MIN + 1, 16383, 16384, 16385, 34834, 35947, 134345, 1_000_001]:  # fmt: skip
        b = bucket_size(n)
        assert b >= max(n, _MIN_BUCKET - 1)
        assert b < 2 * max(n, _MIN_BUCKET)
        # an odd count that XLA:CPU splits keeps an odd length, every other count an even one
        assert b % 2 == (n % 2 if n >= _SPLIT_MIN else 0)
        assert b & (b - 1) == 0 or (b + 1) & b == 0  # 2^k or 2^k - 1


def test_padded_points_give_the_unpadded_kernel_bits():
    """cartesian_to_jacobi pads concrete (n, 3) points to bucket_size(n); the result is the
    unpadded kernel's. Bit for bit where XLA:CPU runs the same loops for both lengths (the
    2-core CI machine: every count checked there); within an ulp on any machine."""
    from jaxmark.spheroidal.coordinates import _cartesian_to_jacobi

    rng = np.random.default_rng(11)
    for n in (5, 1002, 4097, 10921, 10923, 35947):
        p = rng.normal(size=(n, 3)) * rng.uniform(0.2, 2.0, size=(n, 1))
        p[: n // 10, 2] = 0.0  # the focal plane and disc
        want = [np.asarray(a) for a in _cartesian_to_jacobi(p, 0.7)]
        got = cartesian_to_jacobi(p, 0.7)
        for g, w in zip(got, want, strict=True):
            assert isinstance(g, jax.Array) and g.shape == (n,) and g.dtype == jnp.float64
            np.testing.assert_array_max_ulp(np.asarray(g), w, maxulp=1)
            if n < 8192:  # one loop, not split across threads, on any machine
                assert np.asarray(g).tobytes() == w.tobytes()


def test_counts_in_one_bucket_share_one_compilation():
    from jaxmark.spheroidal.coordinates import _cartesian_to_jacobi

    rng = np.random.default_rng(12)
    cartesian_to_jacobi(rng.normal(size=(1500, 3)), 0.7)
    before = _cartesian_to_jacobi._cache_size()
    for n in (1400, 1600, 2000, 1026):  # all padded to 2048
        lam, phi, u = cartesian_to_jacobi(rng.normal(size=(n, 3)), 0.7)
        assert lam.shape == (n,)
    assert _cartesian_to_jacobi._cache_size() == before
    # traced points are not padded
    lam = jax.jit(lambda p: cartesian_to_jacobi(p, 0.7)[0])(jnp.ones((7, 3)))
    assert lam.shape == (7,)
