"""The analysis as a function of the surface (``Params(analysis="surface")``)."""

import math

import numpy as np
import pytest

import jaxmark
from jaxmark.mesh.volume import closed_triangles, framed_volume, volume_frame, volume_moments
from jaxmark.mesh.zoo import zoo_mesh
from jaxmark.scheme.surface import SurfaceAnalyzer
from jaxmark.scheme.surface.charts import chart_xy
from jaxmark.scheme.surface.quadrature import (
    JET_TAPER_LEVEL,
    patch_coefficients,
    patch_derivatives,
    patch_map,
)
from jaxmark.spheroidal.coordinates import du_direction

PARAMS = jaxmark.Params(analysis="surface", n_patches=4, n_high=8)


def _rotation(seed):
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


@pytest.fixture(scope="module")
def blob():
    return jaxmark.bumpy_blob(subdivisions=4)


def test_volume_frame_is_similarity_invariant(blob):
    v, f = blob
    r, t, s = _rotation(3), np.array([0.3, -2.0, 5.0]), 2.7
    w = s * v @ r.T + t
    a, b = volume_frame(v, f), volume_frame(w, f)
    np.testing.assert_allclose(a.apply(v), b.apply(w), atol=1e-10)


@pytest.mark.parametrize("name", ["torus", "hemisphere", "components"])
def test_framed_volume_covariance_is_the_normalized_solids(name):
    """The covariance framed_volume transforms from the first integral is the one the
    normalized surface's own closed volume gives (what the layout's key lines use),
    and the precomputed loops and labels change nothing."""
    from jaxmark.mesh.geometry import boundary_loops, connected_components

    v, f = zoo_mesh(name)
    frame, cov = framed_volume(v, f)
    _, _, direct = volume_moments(closed_triangles(frame.apply(v), f))
    np.testing.assert_allclose(cov, direct, atol=1e-12)
    again, cov2 = framed_volume(v, f, boundary_loops(f), connected_components(len(v), f))
    assert np.array_equal(again.rotation, frame.rotation) and np.array_equal(cov2, cov)
    assert np.isclose(np.trace(cov), 0.6)  # a unit ball maps to a unit ball


@pytest.mark.parametrize("name", ["torus", "hemisphere", "components"])
def test_volume_frame_is_a_function_of_the_surface(name):
    """Two independent tessellations of the same analytic surface: the same frame."""
    v1, f1 = zoo_mesh(name)
    v2, f2 = zoo_mesh(name, n=25000, jitter=0.3, seed=4)
    a, b = volume_frame(v1, f1), volume_frame(v2, f2)
    angle = np.degrees(np.arccos(np.clip((np.trace(a.rotation @ b.rotation.T) - 1) / 2, -1, 1)))
    assert angle < 0.05
    assert np.linalg.norm(a.centroid - b.centroid) * a.scale < 1e-3
    assert abs(b.scale / a.scale - 1) < 1e-3


def test_chart_is_geodesic_polar_on_its_sphere():
    k, c = 2.0, np.array([0.0, 0.0, 0.5])  # sphere of radius 0.5 centred at the origin
    e1, e2, nu = np.eye(3)
    th, ph = np.random.default_rng(0).uniform([0.0, 0.0], [2.5, 2 * np.pi], size=(50, 2)).T
    p = 0.5 * np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], 1)
    xy = chart_xy(p, c, e1, e2, nu, k)
    np.testing.assert_allclose(np.hypot(xy[:, 0], xy[:, 1]), 0.5 * th, rtol=1e-12)
    np.testing.assert_allclose(np.arctan2(xy[:, 1], xy[:, 0]) % (2 * np.pi), ph, atol=1e-12)
    # k = 0 on the tangent plane: the plane's own coordinates.
    np.testing.assert_allclose(chart_xy(p * [1, 1, 0] + c, c, e1, e2, nu, 0.0), p[:, :2])


@pytest.fixture(scope="module")
def analysed(blob):
    v, f = blob
    an = SurfaceAnalyzer(len(v), f, PARAMS)
    return an, v, an.analyze(v, jaxmark.key_streams("surface test"), with_maps=False)


def test_analysis_is_deterministic_and_places_the_patches(analysed):
    an, v, a = analysed
    assert len(a.patch_ids) == PARAMS.n_patches
    b = an.analyze(v, jaxmark.key_streams("surface test"), with_maps=False)
    assert np.array_equal(a.coeffs, b.coeffs)  # bit for bit
    assert np.all(np.isfinite(a.coeffs))


def test_patch_map_matches_finite_differences(analysed):
    """The derivative map (patch frame held) against central differences of the
    quadrature when a few vertices move along their spheroidal height."""
    an, v, a = analysed
    p = PARAMS
    q = a.patches[0]
    lam, phi, u = a.jacobi
    dirs = np.asarray(du_direction(lam, phi, u, p.eps))
    m = patch_map(a.normalized, an.faces, q.faces, dirs, q.frame, p.n_high, p.taper)
    y, f = a.normalized, an.faces
    rng = np.random.default_rng(1)
    for col in rng.choice(len(m.columns), 3, replace=False):
        # h near eps^(1/3), the central difference's best step: at h = 1e-6 its
        # rounding error reached the tolerance (1.1e-6 relative on one column,
        # against 8.6e-8 at 1e-5), so a change of the frame by 3e-16 failed it.
        i, h = m.columns[col], 1e-5
        ys = []
        for sgn in (1, -1):
            yy = y.copy()
            yy[i] += sgn * h * dirs[i]
            ys.append(patch_coefficients(yy[f[q.faces]], q.frame, p.n_high, p.taper))
        fd = (ys[0] - ys[1]) / (2 * h)
        np.testing.assert_allclose(m.matrix[:, col], fd, atol=1e-6 * np.abs(fd).max())


def test_embedders_maps_are_the_exact_maps_to_a_percent(analysed):
    """The embedder's maps take the taper band unrefined (``JET_TAPER_LEVEL``): they
    differ from the exact derivatives (the test above), on the same columns, by at
    most 2% (Frobenius, per patch; measured 1e-4 to 1.2e-2 on the bunny, fandisk,
    tube, coarse sphere and plate); the analyzer's maps are exactly those."""
    an, v, a = analysed
    p = PARAMS
    dirs = an.step_directions(a)
    with_maps = an.with_maps(a)
    for q, framed in zip(a.patches, with_maps.maps, strict=True):
        args = (a.normalized, an.faces, q.faces, dirs, q.frame, p.n_high, p.taper)
        exact, g = patch_derivatives(*args)
        jet, g_jet = patch_derivatives(*args, JET_TAPER_LEVEL)
        assert np.array_equal(jet.columns, exact.columns)
        assert np.linalg.norm(jet.matrix - exact.matrix) <= 0.02 * np.linalg.norm(exact.matrix)
        assert np.linalg.norm(g_jet - g) <= 0.02 * np.linalg.norm(g)
        assert np.array_equal(framed.direct, jet.matrix[an.keep])


def test_frame_sensitivity_matches_finite_differences(analysed):
    """d coeffs / d (c, e1, e2, nu, k) from the one-pass kernel (the basis
    differentiated along q only, then the chain rule) against central differences
    of the quadrature with each frame entry moved."""
    an, v, a = analysed
    p = PARAMS
    q = a.patches[1]
    y, f = a.normalized, an.faces
    _, sens = patch_derivatives(y, f, q.faces, an.step_directions(a), q.frame, p.n_high, p.taper)
    names = ("centre", "e1", "e2", "normal")
    for j in (0, 2, 4, 7, 11, 12):
        h = 1e-6
        out = []
        for sgn in (1, -1):
            fr = q.frame
            if j < 12:
                vec = np.array(getattr(fr, names[j // 3]), dtype=np.float64)
                vec[j % 3] += sgn * h
                fr = fr._replace(**{names[j // 3]: vec})
            else:
                fr = fr._replace(curvature=fr.curvature + sgn * h)
            out.append(patch_coefficients(y[f[q.faces]], fr, p.n_high, p.taper))
        fd = (out[0] - out[1]) / (2 * h)
        np.testing.assert_allclose(sens[:, j], fd, atol=1e-6 * np.abs(fd).max())


def test_patch_frame_gradients(analysed):
    """The JAX patch frame (the window's fixed-point steps, the curvature fit) has the
    derivatives ``jax.test_util.check_grads`` expects, forward and reverse."""
    import jax.numpy as jnp
    from jax.test_util import check_grads

    from jaxmark.scheme.surface.frame_derivative import (
        curvature_of_surface,
        padded_corners,
        window_of_surface,
    )

    an, _, a = analysed
    q = a.patches[0]
    near, win, inner, cut = (
        padded_corners(a.normalized, an.faces, idx)[:2] for idx in q.frame.support
    )
    args = (jnp.asarray(q.point), jnp.asarray(q.direction), jnp.asarray(q.reference))

    def head(tw):
        return window_of_surface(near, (tw, win[1]), *args, q.frame.radius)

    check_grads(head, (jnp.asarray(win[0]),), order=1, modes=("fwd", "rev"), eps=1e-6)
    h0 = head(jnp.asarray(win[0]))

    def curv(ti, tc, h):
        return curvature_of_surface((ti, inner[1]), (tc, cut[1]), h, q.frame.radius)

    assert inner[1].sum() > 0 and cut[1].sum() > 0  # both rules are exercised
    corners = (jnp.asarray(inner[0]), jnp.asarray(cut[0]), h0)
    check_grads(curv, corners, order=1, modes=("fwd", "rev"), eps=1e-6)


def test_placed_frames_are_the_jax_frame_function(analysed):
    """Every placed patch's frame (the layout's one-pass fixed-point kernel on the host
    side) equals :func:`frame_of_surface` (what the embedder differentiates) on the
    faces the frame records, to rounding."""
    import jax.numpy as jnp

    from jaxmark.scheme.surface.frame_derivative import frame_of_surface, padded_corners

    an, _, a = analysed
    for q in a.patches:
        sets = [padded_corners(a.normalized, an.faces, idx)[:2] for idx in q.frame.support]
        got = np.asarray(
            frame_of_surface(*sets, jnp.asarray(q.point), jnp.asarray(q.direction),
                             jnp.asarray(q.reference), q.frame.radius)
        )  # fmt: skip
        fr = q.frame
        want = np.concatenate([fr.centre, fr.e1, fr.e2, fr.normal, [fr.curvature]])
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(1.0, abs(fr.curvature)))


def test_coefficients_are_a_function_of_the_surface(blob):
    """Midpoint subdivision of the identical surface keeps the layout, the curvature
    fits and the coefficients: relative change median 2.8e-8, largest 5.8e-7 measured
    (with the fit's sphere-cut faces on the 7-point rule alone: 3.9e-5 and 2.5e-4)."""
    import igl

    v, f = blob
    vs, fs = igl.upsample(v, f)
    st = jaxmark.key_streams("surface test")
    a = SurfaceAnalyzer(len(v), f, PARAMS).analyze(v, st, with_maps=False)
    b = SurfaceAnalyzer(len(vs), fs, PARAMS).analyze(vs, st, with_maps=False)
    assert np.array_equal(a.patch_ids, b.patch_ids)
    k = np.array(
        [[q.frame.curvature, r.frame.curvature] for q, r in zip(a.patches, b.patches, strict=True)]
    )
    np.testing.assert_allclose(k[:, 1], k[:, 0], rtol=1e-5)
    big = np.abs(a.coeffs) > 10 * PARAMS.t_min
    rel = np.abs(b.coeffs - a.coeffs)[big] / np.abs(a.coeffs[big])
    assert np.median(rel) < 1e-6
    assert rel.max() < 1e-5


def test_coefficients_of_an_open_tube_are_a_function_of_its_surface():
    """The same on the open tube of the zoo, whose faces are about a tenth of L_M: the
    taper's band integrated over finer sub-faces (relative change median 1.2e-10,
    largest 7e-10 measured; with the band on the 7-point rule, 8.5e-6 and 4.0e-5)."""
    import igl

    v, f = zoo_mesh("tube")
    vs, fs = igl.upsample(v, f)
    st = jaxmark.key_streams("surface test")
    a = SurfaceAnalyzer(len(v), f, PARAMS).analyze(v, st, with_maps=False)
    b = SurfaceAnalyzer(len(vs), fs, PARAMS).analyze(vs, st, with_maps=False)
    assert np.array_equal(a.patch_ids, b.patch_ids)
    big = np.abs(a.coeffs) > 10 * PARAMS.t_min
    rel = np.abs(b.coeffs - a.coeffs)[big] / np.abs(a.coeffs[big])
    assert np.median(rel) < 1e-8
    assert rel.max() < 1e-7


def test_composite_rule_is_the_rule_on_each_sub_triangle():
    """The curvature fit's composite rule integrates degree 5 exactly and a function
    with a kink better than the 7-point rule on the whole triangle."""
    from jaxmark.scheme.sampling import RULE_POINTS, RULE_WEIGHTS, composite_rule

    pts, wts = composite_rule(2)
    assert pts.shape == (7 * 16, 3)
    np.testing.assert_allclose(wts.sum(), 1.0, rtol=1e-14)
    np.testing.assert_allclose(pts.sum(axis=1), 1.0, rtol=1e-14)
    # On the triangle (0,0), (1,0), (0,1) (area 1/2): int x^a y^b = a! b! / (a+b+2)!.
    xy = pts[:, 1:]
    for a_, b_ in [(0, 0), (2, 3), (5, 0), (1, 4)]:
        exact = math.factorial(a_) * math.factorial(b_) / math.factorial(a_ + b_ + 2)
        got = 0.5 * wts @ (xy[:, 0] ** a_ * xy[:, 1] ** b_)
        np.testing.assert_allclose(got, exact, rtol=1e-12)

    # max(1 - 4 r^2, 0)^2 about (0.25, 0.25): C^1, cut by its circle, like the fit's weight.
    def kink(q):
        r2 = (q[:, 0] - 0.25) ** 2 + (q[:, 1] - 0.25) ** 2
        return np.maximum(1.0 - 16.0 * r2, 0.0) ** 2

    fine_p, fine_w = composite_rule(6)
    ref = 0.5 * fine_w @ kink(fine_p[:, 1:])
    coarse = 0.5 * RULE_WEIGHTS @ kink(RULE_POINTS[:, 1:])
    assert abs(0.5 * wts @ kink(xy) - ref) < 0.1 * abs(coarse - ref)


def test_curvature_fit_is_the_plain_sum_over_its_rule_points(analysed):
    """The layout's curvature fit (corners taken into the patch frame, rule points
    formed there) equals the obvious sum over every rule point of every face it uses:
    each point formed from its face's corners, its offset from the centre projected on
    the frame's axes one dot product at a time."""
    from jaxmark.scheme.sampling import RULE_POINTS, RULE_WEIGHTS
    from jaxmark.scheme.surface.layout import CURVATURE_REACH, FIT_POINTS, FIT_WEIGHTS, Surface

    an, _, a = analysed
    surface = Surface(a.normalized, an.faces)
    for q in a.patches:
        fr = q.frame
        reach = CURVATURE_REACH * fr.radius
        k, (on_rule, on_composite) = surface.curvature(fr.centre, fr.e1, fr.e2, fr.normal, reach)
        sums = np.zeros(5)
        for face in np.concatenate([on_rule, on_composite]):
            tri = a.normalized[an.faces[face]]
            area = 0.5 * np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0]))
            inner = max(np.sum((tri - fr.centre) ** 2, axis=1)) <= reach * reach
            assert inner == (face in on_rule)
            rule, weights = (RULE_POINTS, RULE_WEIGHTS) if inner else (FIT_POINTS, FIT_WEIGHTS)
            for b, wt in zip(rule, weights, strict=True):
                d = b @ tri - fr.centre
                t2 = (d @ fr.e1) ** 2 + (d @ fr.e2) ** 2
                h = d @ fr.normal
                w = max(1.0 - (d @ d) / reach**2, 0.0) ** 2 * area * wt
                sums += [w, w * t2, w * t2 * t2, w * h, w * t2 * h]
        sw, st, stt, sh, sth = sums
        want = -2.0 * (sw * sth - st * sh) / (sw * stt - st * st)
        np.testing.assert_allclose(k, want, rtol=1e-10)
        np.testing.assert_allclose(k, fr.curvature, rtol=1e-12)


def test_embed_refuses_rather_than_return_an_unmarked_mesh(blob):
    v, f = blob
    mesh = jaxmark.Mesh(vertices=v, faces=f)
    with pytest.raises(jaxmark.EmbeddingError, match="did not converge"):
        jaxmark.embed(mesh, "k", PARAMS.replace(max_iterations=0))


def test_step_is_bounded_on_a_patch_with_fewer_vertices_than_coefficients():
    """A patch map with 20 columns for 45 rows has a singular Gram matrix: the
    minimum-norm step is huge; the Levenberg-Marquardt step stays within the cap."""
    from types import SimpleNamespace

    from jaxmark.scheme.embedder import GramSolver
    from jaxmark.scheme.sampling import PatchMap

    rng = np.random.default_rng(0)
    b = rng.normal(size=(45, 20)) * np.geomspace(1, 1e-9, 20)
    a = SimpleNamespace(maps=[PatchMap(np.arange(20), b)], patch_ids=np.array([0]))
    solver = GramSolver(a, np.ones(20), 45)
    resid = rng.normal(size=(1, 45)) * 1e-3
    free = solver.du(resid, 20)
    bounded = solver.du(resid, 20, cap=1e-2)
    assert np.abs(free).max() > 1e-2
    assert np.abs(bounded).max() <= 1e-2
    assert np.all(np.isfinite(bounded))


def test_full_map_follows_the_patch_frames(analysed, monkeypatch):
    """The map with the patch-frame path (what the embedder's step uses) against
    central differences of the whole blind analysis, the volume frame held (the step
    keeps the volume moments fixed by separate rows)."""
    import jaxmark.scheme.surface.analysis as surface_analysis

    an, v, a = analysed
    a = an.with_maps(a)
    # The candidates' line directions come from the volume's covariance, which the
    # step holds with the same rows: hold it here too.
    _, _, held = volume_moments(closed_triangles(a.normalized, an.faces))
    monkeypatch.setattr(surface_analysis, "framed_volume", lambda *args: (a.frame, held))
    dirs = an.step_directions(a)
    assert np.allclose(np.linalg.norm(dirs, axis=1), 1.0)
    st = jaxmark.key_streams("surface test")
    m = a.maps[1]
    rng = np.random.default_rng(2)
    # Columns whose influence finite differences of the whole analysis can resolve
    # (the window's far faces move the coefficients by 1e-8 and less).
    size = np.abs(m.matrix).max(axis=0)
    measurable = np.flatnonzero(size >= 1e-2 * size.max())
    for col in rng.choice(measurable, 2, replace=False):
        i, h = m.columns[col], 1e-6
        out = []
        for sgn in (1, -1):
            y = a.normalized.copy()
            y[i] += sgn * h * dirs[i]
            b = an.analyze(a.frame.invert(y), st, with_maps=False)
            assert np.array_equal(b.patch_ids, a.patch_ids)
            out.append(b.coeffs[1, an.rows])
        fd = (out[0] - out[1]) / (2 * h)
        np.testing.assert_allclose(m.matrix[:, col], fd, atol=1e-4 * np.abs(fd).max())


def test_step_directions_are_the_vertex_normals(blob):
    """The embedder moves vertices along their unit normals (outward on a closed
    surface: the enclosed volume grows along them)."""
    v, f = blob
    an = SurfaceAnalyzer(len(v), f, PARAMS)
    a = an.analyze(v, jaxmark.key_streams("surface test"), with_maps=False)
    d = an.step_directions(a)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    y = a.normalized

    def volume(yy):
        t = yy[f]
        return np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0

    assert volume(y + 1e-4 * d) > volume(y) > 0
    # On a sphere (frame centred on it) the normals are radial.
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=3)
    vs, fs = np.asarray(s.vertices) * 2.0 + 1.0, np.asarray(s.faces)
    an = SurfaceAnalyzer(len(vs), fs, PARAMS)
    a = an.analyze(vs, jaxmark.key_streams("surface test"), with_maps=False)
    radial = a.normalized / np.linalg.norm(a.normalized, axis=1)[:, None]
    assert np.min(np.einsum("ij,ij->i", an.step_directions(a), radial)) > 0.999


@pytest.mark.parametrize(("shape", "mrms_bound"), [("torus", 1.5e-4), ("plate", 1e-4)])
def test_embedding_converges(shape, mrms_bound):
    """4k vertices, K = 4, N_H = 8. The torus (genus 1): with the spheroidal-height
    step and a patch normal of the patch's own size the loop needed 11 iterations
    and MRMS 3.0e-4 (and stalled at D_L 0.78 on the 10k torus); along the normals
    with the broad normal window, 2 and 7.7e-5. The relief plate (a thin height
    field): with the spheroidal height as the analysed function (the plate lies in
    the reference spheroid's equatorial plane, where u is even in the normal
    coordinate) the loop stopped at D_L 0.824 after 12 iterations and embedding was
    refused; with the height along the patch normal, 2 iterations, MRMS 3.0e-5."""
    from jaxmark import metrics

    v, f = zoo_mesh(shape, n=4000)
    p = jaxmark.Params(analysis="surface", n_patches=4, n_high=8)
    key = f"{shape} test"
    marked, trace = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), key, p, return_trace=True)
    assert len(trace.d_low) - 1 <= 4
    assert trace.d_low[-1] >= 0.999
    assert metrics.mrms(v, f, np.asarray(marked.vertices), f) <= mrms_bound
    assert jaxmark.detect(marked, key, p).watermarked


def test_aimed_rows_stop_at_the_degree_the_patch_can_move():
    """A patch map whose rows above degree 3 depend on the lower ones (a patch with
    too few vertices): the step aims at degrees <= 3 only; a well-spread map at all;
    never fewer than the low band's."""
    from jaxmark.scheme.embedder import aimed_rows

    rng = np.random.default_rng(1)
    degrees = np.repeat(np.arange(1, 7), 3)  # 18 rows, degrees 1..6
    low = degrees <= 3
    good = rng.normal(size=(18, 200))
    assert aimed_rows(good @ good.T, degrees, 2).all()
    bad = good.copy()
    bad[~low] = rng.normal(size=(int((~low).sum()), int(low.sum()))) @ bad[low]
    assert np.array_equal(aimed_rows(bad @ bad.T, degrees, 2), low)
    worse = good.copy()
    worse[degrees == 2] = worse[degrees == 1]
    assert np.array_equal(aimed_rows(worse @ worse.T, degrees, 2), degrees <= 2)


def test_solver_leaves_the_rows_it_does_not_aim_at():
    """With some rows left out of the aim, the step hits the aimed rows exactly and
    does not depend on the residuals of the others; aiming at all rows changes
    nothing (bit for bit)."""
    from types import SimpleNamespace

    from jaxmark.scheme.embedder import GramSolver
    from jaxmark.scheme.sampling import PatchMap

    rng = np.random.default_rng(2)
    b = rng.normal(size=(30, 60))
    a = SimpleNamespace(maps=[PatchMap(np.arange(60), b)], patch_ids=np.array([0]))
    mass = rng.uniform(0.5, 2.0, 60)
    resid = rng.normal(size=(1, 30))
    plain = GramSolver(a, mass, 30)
    all_aimed = GramSolver(a, mass, 30)
    all_aimed.aim(np.ones((1, 30), bool))
    assert np.array_equal(plain.du(resid, 60), all_aimed.du(resid, 60))
    aimed = np.arange(30) < 12
    s = GramSolver(a, mass, 30)
    s.aim(aimed[None])
    du = s.du(resid, 60)
    np.testing.assert_allclose(b[aimed] @ du, resid[0, aimed], atol=1e-10)
    other = resid.copy()
    other[0, ~aimed] = rng.normal(size=int((~aimed).sum()))
    np.testing.assert_array_equal(s.du(other, 60), du)


def test_framed_maps_give_the_dense_maps_step():
    """Patch maps stored as D + G T (FramedMap: the frame's low-rank part apart) give
    the step's Gram matrix, frame constraints and step of the same maps stored dense,
    to rounding; on overlapping patches whose own and frame columns overlap."""
    from types import SimpleNamespace

    from jaxmark.scheme.embedder import GramSolver
    from jaxmark.scheme.sampling import FramedMap, PatchMap

    rng = np.random.default_rng(3)
    n, r = 300, 20
    framed = []
    for lo in (0, 90, 200):
        own = np.arange(lo, lo + 60)
        window = np.sort(rng.choice(n, 180, replace=False))
        framed.append(FramedMap(own, rng.normal(size=(r, 60)), window,
                                rng.normal(size=(r, 13)), rng.normal(size=(13, 180))))  # fmt: skip
    dense = [PatchMap(m.columns, m.matrix) for m in framed]
    u = rng.normal(size=n)
    for m, d in zip(framed, dense, strict=True):  # the dense form is D + G T
        want = m.direct @ u[m.direct_columns] + m.g @ (m.tu @ u[m.frame_columns])
        np.testing.assert_allclose(d.matrix @ u[d.columns], want, rtol=1e-12)
    mass = rng.uniform(0.5, 2.0, n)
    cons = rng.normal(size=(4, n))
    resid = rng.normal(size=(3, r))
    steps = []
    for maps in (framed, dense):
        s = GramSolver(SimpleNamespace(maps=maps), mass, r, cons)
        steps.append((s.gram, s.du(resid, n)))
    np.testing.assert_allclose(
        steps[0][0], steps[1][0], rtol=0, atol=1e-10 * np.abs(steps[1][0]).max()
    )
    np.testing.assert_allclose(
        steps[0][1], steps[1][1], rtol=0, atol=1e-10 * np.abs(steps[1][1]).max()
    )
    du = steps[0][1]
    for k, d in enumerate(dense):  # the step hits every patch's residual, keeps the rows
        np.testing.assert_allclose(d.matrix @ du[d.columns], resid[k], atol=1e-8)
    np.testing.assert_allclose(cons @ du, 0.0, atol=1e-8 * np.abs(cons).max() * np.abs(du).max())


def test_coarse_mesh_embeds_in_a_few_iterations():
    """The 1k-vertex zoo mesh: its small patches cannot move all 88 rows (their maps
    are rank-deficient from degree 8 on); aiming at every row left the loop at its
    12-iteration cap (D_L 0.995, MRMS 5.9e-4). Aiming each patch at the degrees its
    vertices can move: 2 iterations, MRMS 1.8e-4."""
    from jaxmark import metrics

    v, f = zoo_mesh("coarse")
    p = jaxmark.Params(analysis="surface")
    key = "bench key 0"
    marked, trace = jaxmark.embed(jaxmark.Mesh(vertices=v, faces=f), key, p, return_trace=True)
    assert len(trace.d_low) - 1 <= 4
    assert metrics.mrms(v, f, np.asarray(marked.vertices), f) <= 3e-4
    det = jaxmark.detect(marked, key, p)
    assert det.watermarked and det.d_low >= 0.999


def test_more_candidates_change_only_keys_that_ran_out():
    """The candidates and their watermark rows are prefix-stable in n_candidates, so
    raising it changes only a key that placed fewer than K patches; on the relief
    plate "bench key 8" places 6 of 7 within 128 candidates and 7 within the
    default 256."""
    from jaxmark.scheme.keys import watermark_sequence
    from jaxmark.scheme.surface.layout import draw_candidates

    streams = jaxmark.key_streams("bench key 8")
    few, many = draw_candidates(streams, 128, 0.6, 0.9), draw_candidates(streams, 256, 0.6, 0.9)
    for a, b in zip(few, many, strict=True):
        np.testing.assert_array_equal(a, b[:128])
    np.testing.assert_array_equal(
        np.asarray(watermark_sequence(streams, 128, 12)),
        np.asarray(watermark_sequence(streams, 256, 12))[:128],
    )
    v, f = zoo_mesh("plate")
    p = jaxmark.Params(analysis="surface")
    an = SurfaceAnalyzer(len(v), f, p)
    pr = an.prepare(v[an.vertices])
    with pytest.raises(jaxmark.PatchError, match="only 6 of 7"):
        SurfaceAnalyzer(len(v), f, p.replace(n_candidates=128, min_patches=7)).analyze(
            v[an.vertices], streams, prepared=pr, with_maps=False
        )
    a = an.analyze(v[an.vertices], streams, prepared=pr, with_maps=False)
    assert len(a.patch_ids) == 7 and a.patch_ids.max() >= 128


def test_embedding_takes_the_patches_the_layout_places_down_to_min_patches():
    """Where the key's candidates run out before K patches (the relief plate, "bench
    key 8", 128 candidates: 6 of 7), the mark goes into the placed ones and detection
    finds it; ``min_patches`` above that refuses, with a one-line error that says how
    many were placed and how many embedding needs."""
    from jaxmark import metrics

    v, f = zoo_mesh("plate")
    p = jaxmark.Params(analysis="surface", n_candidates=128)
    mesh = jaxmark.Mesh(vertices=v, faces=f)
    marked, trace = jaxmark.embed(mesh, "bench key 8", p, return_trace=True)
    assert trace.n_patches[0] == 6 and trace.n_patches[-1] == 6
    det = jaxmark.detect(marked, "bench key 8", p)
    assert det.watermarked and det.n_patches == 6 and det.d_low >= 0.999
    assert metrics.mrms(v, f, np.asarray(marked.vertices), f) <= 3e-4
    assert not jaxmark.detect(marked, "another key", p).watermarked
    with pytest.raises(jaxmark.PatchError, match=r"only 6 of 7 .*\(embedding needs 7\)"):
        jaxmark.embed(mesh, "bench key 8", p.replace(min_patches=7))


def test_frame_derivative_holds_the_first_centre(analysed):
    """The patch frame's derivative (the embedder's step) leaves out the one face the
    key line meets: its plane is only the first centre's start, and as a point
    evaluation it was a lever the minimum-norm step overused (one bunny key moved a
    vertex 0.6 edge lengths and stalled). The window's faces keep their derivative."""
    import jax.numpy as jnp

    from jaxmark.scheme.surface.frame_derivative import frame_jacobian, padded_corners

    an, _, a = analysed
    dirs = an.step_directions(a)
    for q in a.patches:
        sets = [padded_corners(a.normalized, an.faces, idx) for idx in q.frame.support]
        near, win, *fit = frame_jacobian(
            *[(jnp.asarray(t), jnp.asarray(m), jnp.asarray(dirs[an.faces[full]]))
              for t, m, full in sets],
            jnp.asarray(q.point),
            jnp.asarray(q.direction),
            jnp.asarray(q.reference),
            q.frame.radius,
        )  # fmt: skip
        assert np.all(np.asarray(near) == 0.0)
        assert np.abs(np.asarray(win)[:3]).max() > 1e-3  # the centre follows the window
        assert all(np.all(np.isfinite(np.asarray(j))) for j in fit)


def test_window_jacobian_through_four_sums_is_the_full_jacobian(analysed):
    """The window's Jacobian, taken in reverse mode over its four sums (cw . nu and the
    vector area) and chained through the head, equals the plain 12-row reverse-mode
    Jacobian of :func:`window_of_surface`, and its head is the function's value."""
    import jax
    import jax.numpy as jnp

    from jaxmark.scheme.surface.frame_derivative import (
        padded_corners,
        window_jacobian,
        window_of_surface,
    )

    def along(jac, dirs):  # each corner's derivative along its direction
        return np.einsum("tpcd,pcd->tpc", np.asarray(jac), np.asarray(dirs))

    an, _, a = analysed
    dirs = an.step_directions(a)
    for q in a.patches[:3]:
        near, win, *_ = (padded_corners(a.normalized, an.faces, idx) for idx in q.frame.support)
        trip = [(jnp.asarray(t), jnp.asarray(m), jnp.asarray(dirs[an.faces[full]]))
                for t, m, full in (near, win)]  # fmt: skip
        args = (jnp.asarray(q.point), jnp.asarray(q.direction), jnp.asarray(q.reference))
        head, jn, jw = window_jacobian(*trip, *args, q.frame.radius)

        def f(tn, tw, trip=trip, args=args, radius=q.frame.radius):
            return window_of_surface((tn, trip[0][1]), (tw, trip[1][1]), *args, radius)

        full_n, full_w = jax.jacrev(f, argnums=(0, 1))(trip[0][0], trip[1][0])
        np.testing.assert_allclose(np.asarray(head), np.asarray(f(trip[0][0], trip[1][0])),
                                   rtol=0, atol=1e-14)  # fmt: skip
        want = along(full_w, trip[1][2])
        np.testing.assert_allclose(np.asarray(jw), want, rtol=0, atol=1e-10 * np.abs(want).max())
        assert np.abs(want).max() > 1e-3
        np.testing.assert_allclose(np.asarray(jn), along(full_n, trip[0][2]),
                                   rtol=0, atol=1e-12)  # fmt: skip


def test_a_candidate_at_another_scale_is_another_patch():
    """The closed loop keys targets, aims and maps by patch, a candidate at a scale:
    the radius unit's drift between iterates (1e-4) keeps the patch, a layout that
    placed the candidate at its next scale (15% smaller) makes a new one."""
    from types import SimpleNamespace

    from jaxmark.scheme.embedder import PatchRegistry

    reg = PatchRegistry()

    def layout(radii):
        return SimpleNamespace(patch_ids=np.array([3, 5]), radii=np.array(radii))

    first = reg.identities(layout([0.30, 0.25]))
    assert reg.identities(layout([0.30003, 0.24998])) == first
    flipped = reg.identities(layout([0.30, 0.25 * 0.85]))
    assert flipped[0] == first[0] and flipped[1] != first[1]
    assert reg.identities(layout([0.3, 0.25])) == first  # and back


def _grid_chart(n=60, jitter=0.0, seed=0):
    """Corner coordinates (F, 3, 2) of a triangulated grid on [-1, 1]^2 (a chart)."""
    x = np.linspace(-1.0, 1.0, n)
    xy = np.stack(np.meshgrid(x, x, indexing="ij"), -1).reshape(-1, 2)
    xy = xy + jitter * (x[1] - x[0]) * np.random.default_rng(seed).normal(size=xy.shape)
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    faces = np.concatenate([np.stack([a, a + n, a + 1], 1), np.stack([a + 1, a + n, a + n + 1], 1)])
    return xy[faces]


def test_fold_test_ignores_folds_of_single_triangles_but_not_of_the_surface():
    """Noise that flips single triangles of a fine chart (reversed faces 2-6% of the
    area) is not a fold: in cells of L_M / 8 it cancels (as in the signed-area
    quadrature); a sheet turned over onto itself is one."""
    from jaxmark.scheme.surface.charts import FOLD_CELL, fold_share, signed_areas

    cell = FOLD_CELL * 1.0  # L_M = 1
    assert fold_share(_grid_chart(), cell) == 0.0
    noisy = _grid_chart(n=120, jitter=0.45)
    a = signed_areas(noisy)
    assert -a[a < 0].sum() / a[a > 0].sum() > 0.02  # the old, per-face rule: a fold
    assert fold_share(noisy, cell) < 0.005
    folded = _grid_chart(n=120).copy()
    x = folded[..., 0]
    folded[..., 0] = np.where(x > 0.5, 1.0 - x, x)  # the strip x > 0.5 turned over
    assert fold_share(folded, cell) > 0.3
    other = np.concatenate([_grid_chart(n=40), _grid_chart(n=40)[:, ::-1]])  # a reversed sheet
    assert fold_share(other, cell) > 0.3


def _grid_surface(n=81, noise=0.0, z=0.0, flip=False, seed=0):
    """A triangulated square [-2, 2]^2 at height z (vertices, faces), optionally with
    vertical noise of spread ``noise`` and reversed orientation."""
    x = np.linspace(-2.0, 2.0, n)
    xy = np.stack(np.meshgrid(x, x, indexing="ij"), -1).reshape(-1, 2)
    h = z + noise * np.random.default_rng(seed).normal(size=len(xy))
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    faces = np.concatenate([np.stack([a, a + n, a + 1], 1), np.stack([a + 1, a + n, a + n + 1], 1)])
    return np.column_stack([xy, h]), (faces[:, ::-1] if flip else faces)


def _reference_window_steps(surf, c, point, r, radius, n_steps):
    """The layout's centre steps for one window, the obvious way: numpy over the faces
    within the window's reach of the first centre (:meth:`Surface.ball`)."""
    from jaxmark.scheme.sampling import RULE_POINTS, RULE_WEIGHTS
    from jaxmark.scheme.surface.layout import WINDOW, window_reach

    s = WINDOW * radius
    idx = surf.ball(c, window_reach(radius))
    tri = surf.vertices[surf.faces[idx]]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    dbl = np.linalg.norm(cross, axis=1)
    pts = np.einsum("kj,fjd->fkd", RULE_POINTS, tri)
    area = 0.5 * dbl[:, None] * RULE_WEIGHTS[None, :]
    nrm = cross / dbl[:, None]
    out = []
    for _ in range(n_steps):
        w = np.exp(-((pts - c) ** 2).sum(axis=2) / (2 * s * s)) * area  # (P, 7)
        mean = np.einsum("fk,fkd->d", w, pts) / w.sum()
        nvec = w.sum(axis=1) @ nrm
        nu = nvec / np.linalg.norm(nvec)
        c = point + ((mean - point) @ nu) / (r @ nu) * r
        out.append((np.linalg.norm(nvec) / (2 * np.pi * s * s), r @ nu, nu, c))
    return out


def test_batched_windows_are_each_window_alone(blob):
    """The batched window kernel against the numpy reference, row by row; and a row's
    result is bit for bit the same alone or beside other windows (which make the
    kernel visit more chunks)."""
    from jaxmark.scheme.surface.layout import CENTRE_STEPS, Surface

    v, f = blob
    surf = Surface(v / np.abs(v).max(), f)
    rng = np.random.default_rng(3)
    faces = rng.choice(len(f), 6, replace=False)
    c0 = surf.centroid[faces]
    r = c0 / np.linalg.norm(c0, axis=1, keepdims=True)
    point, radius = 0.5 * c0, rng.uniform(0.1, 0.5, 6)
    batch = surf.window_steps(c0, point, r, radius)
    for k in range(6):
        alone = surf.window_steps(c0[k : k + 1], point[k : k + 1], r[k : k + 1], radius[k : k + 1])
        for a, b in zip(alone, batch, strict=True):
            assert np.array_equal(a[0], b[k])
        want = _reference_window_steps(surf, c0[k], point[k], r[k], radius[k], CENTRE_STEPS)
        for step, (coh, cos_a, nu, c) in enumerate(want):
            np.testing.assert_allclose(batch[0][k, step], coh, rtol=1e-12)
            np.testing.assert_allclose(batch[1][k, step], cos_a, rtol=1e-12)
            np.testing.assert_allclose(batch[2][k, step], nu, atol=1e-12)
            np.testing.assert_allclose(batch[3][k, step], c, atol=1e-12)


def test_window_coherence_is_the_vector_area_that_roughness_leaves():
    """The window's coherence |int w n dA| / (2 pi s^2): 1 on a plane, the same on the
    plane made rough by noise that flips triangles (its area grows by a third), about
    0 where two opposite sheets meet in the window."""
    from jaxmark.scheme.surface.layout import WINDOW, Surface

    def coherence(v, f):
        surf = Surface(v, f)
        c, r = np.zeros(3), np.array([0.0, 0.0, 1.0])
        coh, _, _, _ = surf.window_steps(c[None], (c - r)[None], r[None], [0.3 / WINDOW])
        return coh[0, 0], float(surf.area.sum())

    flat, area = coherence(*_grid_surface())
    rough, rough_area = coherence(*_grid_surface(noise=0.03))
    assert abs(flat - 1.0) < 1e-3
    assert rough_area > 1.3 * area  # the old ratio, over int w dA, drops with it
    assert abs(rough - flat) < 0.02
    (v1, f1), (v2, f2) = _grid_surface(), _grid_surface(z=0.01, flip=True)
    two, _ = coherence(np.concatenate([v1, v2]), np.concatenate([f1, f2 + len(v1)]))
    assert two < 0.05


def test_padded_count_is_two_shapes_per_doubling():
    """The one padding rule of the window table and the frame derivative's supports."""
    from jaxmark.scheme.surface.frame_derivative import support_size
    from jaxmark.scheme.surface.window import padded_count

    assert [padded_count(n, 2) for n in (1, 2, 3, 4, 5, 7, 9, 13, 137)] == [
        2,
        2,
        3,
        4,
        6,
        8,
        12,
        16,
        192,
    ]
    assert [support_size(n) for n in (1, 1024, 1025, 1537, 2049, 69451)] == [
        1024, 1024, 1536, 2048, 3072, 98304,
    ]  # fmt: skip
