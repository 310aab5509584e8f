"""A zoo of procedural test shapes, each an analytic surface sampled at a chosen resolution.

Every shape is a fixed analytic surface (a parametric map or the zero set of an implicit
function), so the same surface can be tessellated at any resolution and in independent
ways: that is what a test of tessellation independence needs. ``n`` is the approximate
vertex count; two values of ``n`` sample the same surface, never a rescaled one.
``jitter > 0`` (drawn from ``seed``) gives a second, independent tessellation of the same
surface: the parameter samples move tangentially (each ring gets a random phase, each
vertex a random offset of up to ``jitter / 2`` of the local spacing; for the sphere-based
shapes the sampling sphere is also randomly rotated; for the implicit genus-2 surface the
sampling lattice is randomly rotated and shifted). ``relief`` scales the bumps (1, the
default, gives a relief of a few % of the size; 0 gives the smooth base surface).

The shapes are deliberately asymmetric (no mirror or rotational symmetry: the
normalization's sign rule reads the third moments of the surface), carry relief for a
watermark to live in, and are clean meshes: outward-facing, consistently oriented
triangles, no degenerate faces, no duplicate or unreferenced vertices. Each function
returns ``(vertices (n, 3) float64, faces (m, 3) int64)``; :data:`ZOO` maps a name to its
function and :data:`TOPOLOGY` gives the expected ``(genus, boundary loops, components)``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

__all__ = [
    "TOPOLOGY",
    "ZOO",
    "bent_capsule",
    "c_shape",
    "coarse_blob",
    "double_torus",
    "fine_blob",
    "open_hemisphere",
    "open_tube",
    "relief_plate",
    "three_bodies",
    "torus",
    "zoo_mesh",
]

MeshArrays = tuple[np.ndarray, np.ndarray]
_TAU = 2.0 * np.pi
_SQ3 = np.sqrt(3.0)


# ----------------------------------------------------------------------------- helpers


def _check_args(n: int, jitter: float, minimum: int = 50) -> None:
    if int(n) < minimum:
        raise ValueError(f"n (the approximate vertex count) must be at least {minimum}, got {n}")
    if not 0.0 <= jitter < 0.5:
        raise ValueError(f"jitter must lie in [0, 0.5), got {jitter}")


def _warp(p: np.ndarray, c: tuple[float, ...]) -> np.ndarray:
    """A smooth near-identity quadratic map of space (orientation preserving for small c).

    It bends every shape a little in all three directions, which gives third moments
    along all the principal axes.
    """
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    return np.stack(
        [
            x + c[0] * y * y + c[1] * z * z + c[2] * y * z,
            y + c[3] * x * x + c[4] * z * z + c[5] * x * z,
            z + c[6] * x * x + c[7] * y * y + c[8] * x * y,
        ],
        axis=-1,
    )


def _face_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Area-weighted face normals (twice the area times the unit normal)."""
    return np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])


def _orient(
    v: np.ndarray, f: np.ndarray, outward: Callable[[np.ndarray], np.ndarray] | None = None
) -> np.ndarray:
    """Flip all faces if they face inward: by the signed volume (closed meshes), else by
    the agreement of the face normals with the reference directions ``outward(centers)``."""
    nrm = _face_normals(v, f)
    cen = v[f].mean(axis=1)
    if outward is None:
        score = np.einsum("ij,ij->", cen, nrm)  # 6 * signed volume
    else:
        score = np.einsum("ij,ij->", outward(cen), nrm)
    return f if score > 0 else f[:, ::-1].copy()


# ---------------------------------------------------------------- ring tessellations


def _zip_rings(ia: np.ndarray, a: np.ndarray, ib: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Triangulate the strip between ring A (lower t) and ring B (higher t).

    ``a`` and ``b`` are the increasing (unwrapped) angles of the rings' vertices. The
    triangles are made by merging the two angle sequences, so every triangle is
    counter-clockwise in the (angle, t) parameter plane and the strip is covered once.
    """
    p, q = len(ia), len(ib)
    d = np.mod(b - a[0] + np.pi, _TAU) - np.pi
    s = int(np.argmin(np.abs(d)))
    order = (s + np.arange(q)) % q
    jb = ib[order]
    bu = a[0] + d[s] + np.mod(b[order] - b[s], _TAU)
    ev = np.concatenate([a[1:], [a[0] + _TAU], bu[1:], [bu[0] + _TAU]])
    kind = np.concatenate([np.zeros(p, bool), np.ones(q, bool)])
    srt = np.argsort(ev, kind="stable")
    kb = kind[srt]
    i = np.cumsum(~kb) - (~kb)
    j = np.cumsum(kb) - kb
    ta = np.stack([ia[i % p], ia[(i + 1) % p], jb[j % q]], axis=1)
    tb = np.stack([ia[i % p], jb[(j + 1) % q], jb[j % q]], axis=1)
    return np.where(kb[:, None], tb, ta)


def _ring_mesh(
    fun: Callable[[np.ndarray, np.ndarray], np.ndarray],
    t0: float,
    t1: float,
    ends: str,
    n: int,
    jitter: float,
    seed: int,
) -> MeshArrays:
    """Tessellate the parametric surface ``fun(t, phi)`` (``phi`` 2 pi periodic) in rings.

    ``ends``: ``"poles"`` (``fun(t0, .)`` and ``fun(t1, .)`` are single points: a closed
    genus-0 surface), ``"open"`` (two boundary rings), ``"periodic"`` (``fun`` is also
    periodic in ``t`` with period ``t1 - t0``: a torus) or ``"pole_open"`` (a disk: a pole at
    ``t0``, the boundary at ``t1``). The rings are spaced evenly in the mean arclength along
    ``t``, their vertices evenly in arclength along the ring, with about equilateral
    triangles of the edge length that gives ``n`` vertices. The sampling only chooses
    points of the surface; the surface itself is ``fun``'s image, whatever ``n``.
    """
    n_t, n_p = 513, 256
    tr = np.linspace(t0, t1, n_t)
    pf = np.linspace(0.0, _TAU, n_p + 1)
    grid = fun(tr[:, None], pf[None, :])
    circ = np.linalg.norm(np.diff(grid, axis=1), axis=-1).sum(axis=1)
    step = np.linalg.norm(np.diff(grid[:, :-1], axis=0), axis=-1).mean(axis=1)
    s = np.concatenate([[0.0], np.cumsum(step)])
    total = s[-1]
    area = float(np.sum(0.5 * (circ[1:] + circ[:-1]) * step))
    h = np.sqrt(2.0 * area / (_SQ3 * n))
    k_rows = max(3, int(round(total / (0.5 * _SQ3 * h))))
    rows = {
        "poles": np.arange(1, k_rows),
        "open": np.arange(k_rows + 1),
        "periodic": np.arange(k_rows),
        "pole_open": np.arange(1, k_rows + 1),
    }[ends]
    t_rows = np.interp(total * np.arange(k_rows + 1) / k_rows, s, tr)
    gaps = np.diff(t_rows)
    t_k = t_rows[rows]
    # arclength along each ring, for an even spacing of its vertices
    ring = fun(t_k[:, None], pf[None, :])
    cum = np.concatenate(
        [np.zeros((len(rows), 1)), np.cumsum(np.linalg.norm(np.diff(ring, axis=1), axis=-1), 1)],
        axis=1,
    )
    m_k = np.maximum(3, np.rint(cum[:, -1] / h).astype(np.int64))
    frac = cum / cum[:, -1:]
    rng = np.random.default_rng(seed)
    start = 1 if ends in ("poles", "pole_open") else 0
    ts, phis, rings = [], [], []
    count = start
    for k, r in enumerate(rows):
        m = int(m_k[k])
        if jitter > 0:
            phase = rng.uniform(0.0, 1.0)
            u = (phase + np.arange(m) + 0.5 * jitter * rng.uniform(-1.0, 1.0, m)) / m
        else:
            u = (0.5 * (r % 2) + np.arange(m)) / m
        phi = _TAU * np.floor(u) + np.interp(np.mod(u, 1.0), frac[k], pf)
        boundary = (ends == "open" and r in (0, k_rows)) or (ends == "pole_open" and r == k_rows)
        t = np.full(m, t_k[k])
        if jitter > 0 and not boundary:
            lower = gaps[r - 1] if r >= 1 else gaps[-1]
            upper = gaps[r] if r < k_rows else lower
            t = t + 0.5 * jitter * min(lower, upper) * rng.uniform(-1.0, 1.0, m)
        ts.append(t)
        phis.append(phi)
        rings.append((np.arange(count, count + m), phi))
        count += m
    tv = np.concatenate(ts)
    pv = np.concatenate(phis)
    verts = [fun(tv, pv)]
    faces = [_zip_rings(*rings[k], *rings[k + 1]) for k in range(len(rings) - 1)]
    if ends == "periodic":
        faces.append(_zip_rings(*rings[-1], *rings[0]))
    if start:
        verts.insert(0, fun(np.array([t0]), np.array([0.0])))
        ib = rings[0][0]
        faces.append(np.stack([np.zeros_like(ib), np.roll(ib, -1), ib], axis=1))
    if ends == "poles":
        ia = rings[-1][0]
        faces.append(np.stack([ia, np.roll(ia, -1), np.full_like(ia, count)], axis=1))
        verts.append(fun(np.array([t1]), np.array([0.0])))
    v = np.ascontiguousarray(np.concatenate(verts), dtype=np.float64)
    return v, np.concatenate(faces).astype(np.int64)


# ------------------------------------------------------------- sphere tessellations


def _geodesic_sphere(n: int, jitter: float, seed: int) -> MeshArrays:
    """A geodesic (frequency-subdivided icosahedron) unit sphere with about ``n`` vertices.

    Frequency ``k`` gives ``10 k^2 + 2`` vertices. With ``jitter > 0`` it is randomly rotated
    and its vertices are moved tangentially by up to ``jitter / 2`` of the edge length.
    """
    k = max(2, int(round(np.sqrt(max(n - 2, 1) / 10.0))))
    ico = trimesh.creation.icosahedron()
    cv = np.asarray(ico.vertices, dtype=np.float64)
    cv /= np.linalg.norm(cv, axis=1, keepdims=True)
    cf = np.asarray(ico.faces, dtype=np.int64)
    ii, jj = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
    keep = ii + jj <= k
    ii, jj = ii[keep], jj[keep]
    local = -np.ones((k + 2, k + 2), np.int64)
    local[ii, jj] = np.arange(len(ii))
    up = (ii + jj) <= k - 1
    dn = (ii + jj) <= k - 2
    tri = np.concatenate(
        [
            np.stack([local[ii, jj], local[ii + 1, jj], local[ii, jj + 1]], 1)[up],
            np.stack([local[ii + 1, jj], local[ii + 1, jj + 1], local[ii, jj + 1]], 1)[dn],
        ]
    )
    a, b, c = cv[cf[:, 0]], cv[cf[:, 1]], cv[cf[:, 2]]
    wi, wj = (ii / k)[None, :, None], (jj / k)[None, :, None]
    pts = a[:, None] + (b - a)[:, None] * wi + (c - a)[:, None] * wj
    pts = pts.reshape(-1, 3)
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    faces = (tri[None] + (np.arange(len(cf)) * len(ii))[:, None, None]).reshape(-1, 3)
    pairs = cKDTree(pts).query_pairs(1e-9, output_type="ndarray")
    graph = coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(pts), len(pts))
    )
    n_v, label = connected_components(graph, directed=False)
    v = np.zeros((n_v, 3))
    v[label] = pts
    f = label[faces]
    if jitter > 0:
        rng = np.random.default_rng(seed)
        v = v @ Rotation.random(random_state=rng).as_matrix().T
        edge = 1.1 / k  # about the edge length on the unit sphere
        d = rng.uniform(-1.0, 1.0, v.shape)
        d -= np.einsum("ij,ij->i", d, v)[:, None] * v
        v = v + 0.5 * jitter * edge * d / np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]
        v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v, _orient(v, f.astype(np.int64))


def _blob(
    u: np.ndarray,
    waves: np.ndarray,
    cubic: tuple[float, float, float],
    scale: tuple[float, float, float],
    warp: tuple[float, ...],
    relief: float,
) -> np.ndarray:
    """A star-shaped bumpy surface: the unit directions ``u`` mapped to their points.

    ``waves`` rows are (amplitude, wx, wy, wz, phase): plane waves restricted to the sphere.
    """
    r = 1.0 + cubic[0] * u[:, 0] ** 3 + cubic[1] * u[:, 1] ** 3 + cubic[2] * u[:, 2] ** 3
    r = r + relief * np.sum(waves[:, 0] * np.sin(u @ waves[:, 1:4].T + waves[:, 4]), axis=1)
    return _warp(u * r[:, None] * np.asarray(scale), warp)


def _blob_mesh(n, jitter, seed, **shape) -> MeshArrays:
    u, f = _geodesic_sphere(n, jitter, seed)
    v = _blob(u, **shape)
    return v, _orient(v, f)


# --------------------------------------------------------------- implicit surfaces


def _project(fun, p: np.ndarray, steps: int = 3) -> np.ndarray:
    """Newton steps along the gradient onto the zero set of ``fun`` (numerical gradient)."""
    eps = 1e-7
    for _ in range(steps):
        val = fun(p)
        g = np.stack([(fun(p + e) - val) / eps for e in np.eye(3) * eps], axis=1)
        p = p - (val / np.maximum(np.einsum("ij,ij->i", g, g), 1e-12))[:, None] * g
    return p


class _AmbiguousCell(RuntimeError):
    """The lattice met the surface in an ambiguous configuration (a non-manifold result)."""


def _vertex_manifold(f: np.ndarray, n_v: int) -> bool:
    """Whether the faces around every vertex form a single fan (edge-manifold, oriented)."""
    m = len(f)
    key_out = (f * n_v + np.roll(f, -1, axis=1)).ravel()  # corner (i, k): edge f[i,k] -> f[i,k+1]
    key_in = (f * n_v + np.roll(f, 1, axis=1)).ravel()  # edge f[i,k] -> f[i,k-1]
    order = np.argsort(key_out)
    pos = np.clip(np.searchsorted(key_out, key_in, sorter=order), 0, 3 * m - 1)
    hit = key_out[order[pos]] == key_in
    src = np.nonzero(hit)[0]
    g = coo_matrix((np.ones(len(src)), (src, order[pos[hit]])), shape=(3 * m, 3 * m))
    n_fans, _ = connected_components(g, directed=False)
    return n_fans == len(np.unique(f))


def _surface_net(
    fun, hull: np.ndarray, h: float, rot: np.ndarray, shift: np.ndarray, smooth: int = 6
):
    """A mesh of the zero set of ``fun`` (negative inside) by surface nets on a lattice.

    The lattice of spacing ``h`` has axes ``rot`` and origin offset ``shift`` (both only
    choose the sampling) and covers the points ``hull`` with a margin of three cells. One
    vertex per cell that the surface crosses (the mean of the edge crossings, then projected
    onto the surface), one quad per lattice edge that it crosses, split along the shorter
    diagonal; then a few rounds of Laplacian smoothing, each followed by a projection back
    onto the surface. Raises ``_AmbiguousCell`` where the result would not be manifold.
    """
    q = (hull - shift) @ rot
    qlo, qhi = np.floor(q.min(0) / h) - 3, np.ceil(q.max(0) / h) + 3
    axes = [h * np.arange(qlo[a], qhi[a] + 1) for a in range(3)]
    qq = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    world = qq @ rot.T + shift
    val = fun(world.reshape(-1, 3)).reshape(world.shape[:3])
    inside = val < 0
    if inside[[0, -1]].any() or inside[:, [0, -1]].any() or inside[:, :, [0, -1]].any():
        raise RuntimeError("the implicit surface reaches the lattice boundary")
    shape = np.array(inside.shape)
    cells = shape - 1
    cid = -np.ones(cells, np.int64)
    occ = np.zeros(cells, np.int64)
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                occ += inside[dx : dx + cells[0], dy : dy + cells[1], dz : dz + cells[2]]
    active = (occ > 0) & (occ < 8)
    cid[active] = np.arange(active.sum())
    n_v = int(active.sum())
    acc = np.zeros((n_v, 3))
    cnt = np.zeros(n_v)
    quads = []
    for ax in range(3):
        sl0 = [slice(None)] * 3
        sl1 = [slice(None)] * 3
        sl0[ax] = slice(0, -1)
        sl1[ax] = slice(1, None)
        a_in, b_in = inside[tuple(sl0)], inside[tuple(sl1)]
        cross = a_in != b_in
        idx = np.argwhere(cross)
        va = val[tuple(sl0)][cross]
        vb = val[tuple(sl1)][cross]
        t = (va / (va - vb))[:, None]
        pa = world[tuple(sl0)][cross]
        pb = world[tuple(sl1)][cross]
        xp = pa + t * (pb - pa)
        o1, o2 = (ax + 1) % 3, (ax + 2) % 3
        ring = []
        for d1, d2 in ((-1, -1), (0, -1), (0, 0), (-1, 0)):
            c = idx.copy()
            c[:, o1] += d1
            c[:, o2] += d2
            ring.append(cid[c[:, 0], c[:, 1], c[:, 2]])
        quad = np.stack(ring, axis=1)
        flip = ~a_in[cross]  # inside at the upper end: the outward normal is -axis
        quad[flip] = quad[flip][:, ::-1]
        quads.append(quad)
        for k in range(4):
            np.add.at(acc, quad[:, k], xp)
            np.add.at(cnt, quad[:, k], 1.0)
    quads = np.concatenate(quads)
    if (quads < 0).any():
        raise RuntimeError("surface net: a crossing edge without its four cells")
    v = _project(fun, acc / cnt[:, None], steps=4)
    und = np.sort(np.concatenate([quads[:, [k, (k + 1) % 4]] for k in range(4)]), axis=1)
    keys, counts = np.unique(und[:, 0] * n_v + und[:, 1], return_counts=True)
    if (counts != 2).any():
        raise _AmbiguousCell("a lattice face with four crossings")
    e = np.stack([keys // n_v, keys % n_v], axis=1)
    adj = coo_matrix(
        (np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
        shape=(n_v, n_v),
    ).tocsr()
    deg = np.asarray(adj.sum(axis=1)).ravel()
    for _ in range(smooth):
        v = v + 0.5 * (adj @ v / deg[:, None] - v)
        v = _project(fun, v, steps=2)
    d02 = np.linalg.norm(v[quads[:, 0]] - v[quads[:, 2]], axis=1)
    d13 = np.linalg.norm(v[quads[:, 1]] - v[quads[:, 3]], axis=1)
    short = (d02 <= d13)[:, None]
    t1 = np.where(short, quads[:, [0, 1, 2]], quads[:, [0, 1, 3]])
    t2 = np.where(short, quads[:, [0, 2, 3]], quads[:, [1, 2, 3]])
    f = np.concatenate([t1, t2]).astype(np.int64)
    if not _vertex_manifold(f, n_v):
        raise _AmbiguousCell("a lattice cell crossed by two sheets")
    return v, f


def _smin(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """An analytic smooth minimum (a blend of width about ``k``)."""
    return -k * np.logaddexp(-a / k, -b / k)


def _torus_sdf(p, center, axis, big, small):
    """The signed distance to a torus (core circle of radius ``big`` about ``axis``)."""
    d = p - np.asarray(center)
    ax = np.asarray(axis, dtype=np.float64)
    ax = ax / np.linalg.norm(ax)
    z = d @ ax
    rho = np.sqrt(np.maximum(np.einsum("ij,ij->i", d, d) - z * z, 0.0))
    return np.sqrt((rho - big) ** 2 + z * z) - small


# ----------------------------------------------------------------------------- shapes


def torus(n: int = 10_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0) -> MeshArrays:
    """A bumpy, asymmetric torus (genus 1, closed, one component), about ``n`` vertices.

    The tube radius, the radius of the core circle and the height vary around the torus,
    and the cross-section is bean-shaped. Rings run around the main axis.
    """
    _check_args(n, jitter)

    def fun(v, u):
        big = 1.0 + 0.10 * np.sin(u + 0.3) + 0.04 * np.cos(2 * u - 1.0)
        r = 0.34 * (1.0 + 0.22 * np.cos(u - 0.7))
        bump = (
            0.10 * np.sin(5 * u + 2 * v + 0.4)
            + 0.07 * np.cos(3 * u - 3 * v + 1.3)
            + 0.05 * np.sin(9 * u - v + 2.1)
        )
        r = r * (1.0 + relief * bump)
        rho = big + r * np.cos(v)
        z = r * (0.9 * np.sin(v) + 0.2 * np.cos(v) ** 2) + 0.08 * np.sin(u) ** 3
        p = np.stack(np.broadcast_arrays(rho * np.cos(u), 0.9 * rho * np.sin(u), z), axis=-1)
        return _warp(p, (0.03, 0.0, 0.02, 0.05, 0.0, 0.0, 0.04, -0.03, 0.02))

    v, f = _ring_mesh(fun, 0.0, _TAU, "periodic", n, jitter, seed)
    return v, _orient(v, f)


def _genus2_fun(relief: float):
    def fun(p):
        q = _warp(p, (0.0, 0.0, 0.0, 0.06, 0.0, 0.0, 0.05, -0.04, 0.0))
        a = _torus_sdf(q, (-1.0, 0.0, 0.0), (0.0, 0.05, 1.0), 1.0, 0.36)
        b = _torus_sdf(q, (0.82, 0.02, 0.0), (0.0, -0.17, 1.0), 0.8, 0.29)
        x, y, z = q[:, 0], q[:, 1], q[:, 2]
        bump = (
            0.045 * np.sin(4.1 * x + 0.7) * np.sin(3.7 * y - 1.1)
            + 0.030 * np.sin(3.0 * x - 5.0 * y + 6.0 * z + 0.2)
            + 0.022 * np.cos(7.0 * x + 2.0 * y - 0.5)
        )
        return _smin(a, b, 0.1) - relief * bump

    return fun


# the corners of a box that holds the genus-2 surface (for relief up to about 2)
_GENUS2_BOX = np.array([[x, y, z] for x in (-2.6, 2.0) for y in (-1.6, 1.5) for z in (-0.8, 0.7)])


def double_torus(
    n: int = 15_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """A genus-2 closed surface, about ``n`` vertices: two unequal, tilted tori joined by an
    analytic smooth union, with bumps.

    It is the zero set of an implicit function, meshed by surface nets on a lattice and
    projected onto the surface by Newton steps along the gradient, so the vertices lie on
    the analytic surface. ``jitter > 0`` rotates and shifts the lattice at random.
    ``n`` must be at least 1,000 (coarser lattices cannot resolve the tubes).
    """
    _check_args(n, jitter, minimum=1_000)
    fun = _genus2_fun(relief)
    coarse = _genus2_coarse(relief)
    h = _GENUS2_H0 * np.sqrt(len(coarse) / n)
    if jitter > 0:
        rng = np.random.default_rng(seed)
        rot = Rotation.random(random_state=rng).as_matrix()
        shift = jitter * h * rng.uniform(-1.0, 1.0, 3)
    else:
        rot, shift = np.eye(3), np.zeros(3)
    # a lattice that meets the surface ambiguously (rare: near a saddle tangent to a lattice
    # plane) is shifted a little and tried again; the shift only changes the sampling
    for attempt in range(20):
        try:
            v, f = _surface_net(fun, coarse, h, rot, shift + attempt * h * _SHIFTS)
        except _AmbiguousCell:
            continue
        return v, _orient(v, f)
    raise RuntimeError(f"double_torus: no manifold surface net at n={n}")


_GENUS2_H0 = 0.1
_SHIFTS = np.array([0.381966, 0.236068, 0.145898])


@functools.lru_cache(maxsize=8)
def _genus2_coarse(relief: float) -> np.ndarray:
    """The vertices of a coarse surface net (spacing ``_GENUS2_H0``): their number sets the
    spacing for a given ``n`` (the vertex count scales as 1/h^2), their extent the lattice."""
    for attempt in range(20):
        try:
            v, _ = _surface_net(
                _genus2_fun(relief),
                _GENUS2_BOX,
                _GENUS2_H0,
                np.eye(3),
                attempt * _GENUS2_H0 * _SHIFTS,
                smooth=0,
            )
        except _AmbiguousCell:
            continue
        v.flags.writeable = False
        return v
    raise RuntimeError("double_torus: no manifold calibration surface net")


def open_tube(
    n: int = 8_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """An open, bumpy tube (genus 0, two boundary loops), about ``n`` vertices.

    A cylinder-like surface around a gently curved axis, widening towards one end, with an
    elliptic cross-section; normals point away from the axis.
    """
    _check_args(n, jitter)
    v, f = _ring_mesh(_tube_fun(relief), 0.0, 1.0, "open", n, jitter, seed)
    return v, _orient(v, f, _tube_outward)


def _tube_axis(t):
    return 0.25 * t**2 - 0.1 * t, 0.12 * t**3, 2.6 * t


def _tube_fun(relief: float):
    def fun(t, phi):
        cx, cy, cz = _tube_axis(t)
        r = 0.55 * (1.0 + 0.35 * t - 0.25 * t**2 + 0.08 * np.sin(3 * t))
        bump = (
            0.06 * np.sin(4 * phi + 7 * t)
            + 0.05 * np.cos(3 * phi - 11 * t + 0.5)
            + 0.035 * np.sin(phi + 17 * t - 1.0)
        )
        r = r * (1.0 + relief * bump)
        x = cx + 1.1 * r * np.cos(phi)
        y = cy + 0.9 * r * (np.sin(phi) + 0.15 * np.cos(phi) ** 2)
        return np.stack(np.broadcast_arrays(x, y, cz), axis=-1)

    return fun


def _tube_outward(c):
    cx, cy, _ = _tube_axis(c[:, 2] / 2.6)
    return np.stack([c[:, 0] - cx, c[:, 1] - cy, np.zeros(len(c))], axis=1)


def open_hemisphere(
    n: int = 6_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """An open, bumpy half ellipsoid (genus 0, one boundary loop), about ``n`` vertices.

    Semi-axes 1, 0.82, 0.7, cut at its equator and bent a little; normals point outward.
    """
    _check_args(n, jitter)

    def fun(t, phi):
        st = np.sin(t)
        u = np.stack(np.broadcast_arrays(st * np.cos(phi), st * np.sin(phi), np.cos(t)), -1)
        bump = (
            0.05 * np.sin(5 * u[..., 0] + 1.0) * np.cos(4 * u[..., 1] - 0.3)
            + 0.04 * np.sin(6 * u[..., 2] + 3 * u[..., 0] + 0.5)
            + 0.03 * np.cos(7 * u[..., 1] - 5 * u[..., 2] + 1.7)
        )
        r = 1.0 + 0.12 * u[..., 0] ** 3 - 0.08 * u[..., 1] ** 3 + relief * bump
        p = u * r[..., None] * np.array([1.0, 0.82, 0.7])
        return _warp(p, (0.05, 0.0, 0.0, 0.06, 0.03, 0.0, 0.0, 0.0, 0.05))

    v, f = _ring_mesh(fun, 0.0, 0.5 * np.pi, "pole_open", n, jitter, seed)
    return v, _orient(v, f, lambda c: c)


def relief_plate(
    n: int = 8_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """A thin plate with relief: the height field ``z = h(x, y)`` over an irregular,
    elongated (non-square, non-symmetric) planar domain; open, one boundary loop, normals
    towards +z. About ``n`` vertices.
    """
    _check_args(n, jitter)

    def fun(rho, th):
        rb = 1.0 + 0.12 * np.cos(th - 0.4) + 0.07 * np.sin(2 * th + 0.9) + 0.04 * np.cos(3 * th + 2)
        x = 1.35 * rho * rb * np.cos(th)
        y = rho * rb * np.sin(th)
        z = 0.06 * x**2 - 0.04 * y**2 + 0.03 * x * y + 0.02 * x**3
        z = z + relief * (
            0.035 * np.sin(4 * x + 0.5) * np.cos(3 * y - 0.2)
            + 0.025 * np.sin(7 * x - 5 * y + 1.0)
            + 0.02 * np.cos(9 * y + 2 * x)
        )
        return np.stack(np.broadcast_arrays(x, y, z), axis=-1)

    v, f = _ring_mesh(fun, 0.0, 1.0, "pole_open", n, jitter, seed)
    return v, _orient(v, f, lambda c: np.broadcast_to([0.0, 0.0, 1.0], c.shape))


def _swept(profile, spine, frame, bump, relief: float, ell: tuple[float, float, float]):
    """A closed genus-0 body swept along a planar spine: ``profile(theta) -> (s, r)`` with
    ``r = 0`` at ``theta = 0, pi`` (the poles), ``spine(s)`` the centre line and
    ``frame(s) -> (n, b)`` unit vectors across it; ``bump(s, phi)`` the relative relief;
    the cross-section is ``(ell[0] cos phi, ell[1] (sin phi + ell[2] cos^2 phi))`` (bean-like)."""

    def fun(theta, phi):
        s, r = profile(theta)
        r = r * (1.0 + relief * bump(s, phi) * np.sin(theta) ** 2)
        nv, bv = frame(s)
        c = spine(s)
        off = ell[0] * r * np.cos(phi)
        off2 = ell[1] * r * (np.sin(phi) + ell[2] * np.cos(phi) ** 2)
        return c + off[..., None] * nv + off2[..., None] * bv

    return fun


def _capsule_profile(half: float, radius: float, fat: float):
    """A smooth capsule-like meridian: nearly round caps of about ``radius`` and a nearly
    straight middle; ``fat`` makes the end at ``s > 0`` thicker."""
    k = 2.5

    def profile(theta):
        ct = np.cos(theta)
        s = (half - radius) * np.tanh(k * ct) / np.tanh(k) + radius * ct
        r = radius * np.sin(theta) * (1.0 + fat * ct)
        return s, r

    return profile


def bent_capsule(
    n: int = 10_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """An elongated capsule bent like a banana (closed, genus 0; length / thickness > 4),
    thicker at one end, with an unevenly curved centre line; about ``n`` vertices."""
    _check_args(n, jitter)

    def spine(s):
        return np.stack(np.broadcast_arrays(s, 0.12 * s**2 - 0.012 * s**3, 0.0 * s), axis=-1)

    def frame(s):
        dy = 0.24 * s - 0.036 * s**2
        nrm = np.sqrt(1.0 + dy**2)
        nv = np.stack(np.broadcast_arrays(-dy / nrm, 1.0 / nrm, 0.0 * s), axis=-1)
        bv = np.stack(np.broadcast_arrays(0.0 * s, 0.0 * s, 1.0 + 0.0 * s), axis=-1)
        return nv, bv

    def bump(s, phi):
        return (
            0.10 * np.sin(2.2 * s + 3 * phi + 0.3)
            + 0.08 * np.cos(3.1 * s - 2 * phi + 1.0)
            + 0.06 * np.sin(5.3 * s + phi - 2.0)
        )

    base = _swept(_capsule_profile(3.0, 0.55, 0.18), spine, frame, bump, relief, (1.0, 0.9, 0.2))

    def fun(theta, phi):
        return _warp(base(theta, phi), (0.0, 0.02, 0.0, 0.0, 0.04, 0.0, 0.015, 0.0, 0.01))

    v, f = _ring_mesh(fun, 0.0, np.pi, "poles", n, jitter, seed)
    return v, _orient(v, f)


def c_shape(n: int = 12_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0) -> MeshArrays:
    """A C-shaped closed body (genus 0, not star-shaped: its centroid lies outside it), a
    thick tube with round ends bent round about 290 degrees along a spiral arc; about ``n``
    vertices."""
    _check_args(n, jitter)
    rs0 = 1.25
    half = 0.5 * np.deg2rad(290.0) * rs0

    def angle(s):
        return np.pi + s / rs0

    def spine(s):
        a = angle(s)
        rs = rs0 * (1.0 + 0.06 * s)
        return np.stack(np.broadcast_arrays(rs * np.cos(a), rs * np.sin(a), 0.0 * s), axis=-1)

    def frame(s):
        a = angle(s)
        rs = rs0 * (1.0 + 0.06 * s)
        # tangent of (rs cos a, rs sin a): d/ds, with da/ds = 1 / rs0, drs/ds = 0.06 rs0
        tx = 0.06 * rs0 * np.cos(a) - rs / rs0 * np.sin(a)
        ty = 0.06 * rs0 * np.sin(a) + rs / rs0 * np.cos(a)
        tn = np.sqrt(tx**2 + ty**2)
        nv = np.stack(np.broadcast_arrays(ty / tn, -tx / tn, 0.0 * s), axis=-1)
        bv = np.stack(np.broadcast_arrays(0.0 * s, 0.0 * s, 1.0 + 0.0 * s), axis=-1)
        return nv, bv

    def bump(s, phi):
        return (
            0.10 * np.sin(2.9 * s + 2 * phi + 0.7)
            + 0.08 * np.cos(4.3 * s - 3 * phi + 0.2)
            + 0.06 * np.sin(6.1 * s + phi + 1.1)
        )

    base = _swept(
        _capsule_profile(half, 0.42, -0.15), spine, frame, bump, relief, (1.0, 0.8, -0.15)
    )

    def fun(theta, phi):
        return _warp(base(theta, phi), (0.0, 0.03, 0.0, 0.0, 0.02, 0.0, 0.03, -0.02, 0.02))

    v, f = _ring_mesh(fun, 0.0, np.pi, "poles", n, jitter, seed)
    return v, _orient(v, f)


_BODIES = (
    # (size, centre, scale, cubic, waves (amplitude, wx, wy, wz, phase))
    (
        1.0,
        (0.0, 0.0, 0.0),
        (1.3, 1.0, 0.85),
        (0.15, 0.08, -0.06),
        [[0.04, 2.1, -1.3, 1.7, 0.3], [0.03, -1.0, 2.6, 0.8, 1.9], [0.025, 3.9, 1.2, -2.9, 4.0]],
    ),
    (
        0.5,
        (2.4, 0.6, 0.2),
        (1.0, 1.25, 0.8),
        (-0.1, 0.12, 0.05),
        [[0.045, 1.7, 2.2, -1.1, 0.8], [0.03, -2.8, 0.4, 2.3, 2.5]],
    ),
    (
        0.3,
        (-0.6, -2.0, 0.5),
        (0.9, 1.1, 1.35),
        (0.08, -0.05, 0.14),
        [[0.05, -1.9, 1.4, 2.0, 1.2], [0.03, 2.5, -2.1, 0.6, 0.1]],
    ),
)


def three_bodies(
    n: int = 12_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """Three separate bumpy closed bodies of sizes 1, 0.5 and 0.3 (three components, each
    genus 0; the first is clearly the largest); about ``n`` vertices shared out by area."""
    _check_args(n, jitter)
    weight = np.array([b[0] ** 2 * np.prod(b[2]) ** (2 / 3) for b in _BODIES])
    share = n * weight / weight.sum()
    vs, fs, off = [], [], 0
    for k, (size, centre, scale, cubic, waves) in enumerate(_BODIES):
        v, f = _blob_mesh(
            max(int(share[k]), 50),
            jitter,
            seed + k,
            waves=np.asarray(waves),
            cubic=cubic,
            scale=tuple(size * np.asarray(scale)),
            warp=(0.04 / size, 0.0, 0.0, 0.0, 0.03 / size, 0.0, 0.05 / size, 0.0, 0.0),
            relief=relief,
        )
        vs.append(v + np.asarray(centre))
        fs.append(f + off)
        off += len(v)
    return np.concatenate(vs), np.concatenate(fs)


_COARSE = {
    "waves": np.array(
        [[0.045, 2.1, -1.3, 1.7, 0.3], [0.035, -1.0, 2.6, 0.8, 1.9], [0.03, 1.4, 0.9, -2.9, 4.0]]
    ),
    "cubic": (0.22, 0.14, -0.1),
    "scale": (1.5, 1.0, 0.75),
    "warp": (0.05, 0.0, 0.0, 0.0, 0.04, 0.0, 0.06, 0.0, 0.0),
}

_FINE = {
    "waves": np.array(
        [
            [0.035, 2.1, -1.3, 1.7, 0.3],
            [0.03, -1.0, 2.6, 0.8, 1.9],
            [0.015, 5.3, 4.1, -2.2, 4.0],
            [0.012, -3.7, 6.2, 4.4, 0.6],
            [0.010, 7.5, -2.9, 5.1, 2.2],
            [0.008, -6.1, -5.8, 7.3, 5.0],
        ]
    ),
    "cubic": (0.18, -0.12, 0.1),
    "scale": (1.4, 1.1, 0.8),
    "warp": (0.0, 0.04, 0.0, 0.05, 0.0, 0.0, 0.0, 0.06, 0.0),
}


def coarse_blob(
    n: int = 1_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """A coarse closed genus-0 blob: egg-like, anisotropic, with broad bumps; a geodesic
    sphere of ``10 k^2 + 2`` vertices (``k`` from ``n``: 1,002 for the default) mapped onto
    the analytic surface."""
    _check_args(n, jitter)
    return _blob_mesh(n, jitter, seed, relief=relief, **_COARSE)


def fine_blob(
    n: int = 200_000, jitter: float = 0.0, seed: int = 0, relief: float = 1.0
) -> MeshArrays:
    """A fine closed genus-0 blob with relief at several scales; a geodesic sphere of
    ``10 k^2 + 2`` vertices (198,812 for the default) mapped onto the analytic surface."""
    _check_args(n, jitter)
    return _blob_mesh(n, jitter, seed, relief=relief, **_FINE)


ZOO: dict[str, Callable[..., MeshArrays]] = {
    "torus": torus,
    "genus2": double_torus,
    "tube": open_tube,
    "hemisphere": open_hemisphere,
    "plate": relief_plate,
    "capsule": bent_capsule,
    "c_shape": c_shape,
    "components": three_bodies,
    "coarse": coarse_blob,
    "fine": fine_blob,
}
"""Name -> shape function; its defaults give 5k-30k vertices ("coarse" ~1k, "fine" ~200k)."""

TOPOLOGY: dict[str, tuple[int, int, int]] = {
    "torus": (1, 0, 1),
    "genus2": (2, 0, 1),
    "tube": (0, 2, 1),
    "hemisphere": (0, 1, 1),
    "plate": (0, 1, 1),
    "capsule": (0, 0, 1),
    "c_shape": (0, 0, 1),
    "components": (0, 0, 3),
    "coarse": (0, 0, 1),
    "fine": (0, 0, 1),
}
"""Name -> (total genus, number of boundary loops, number of connected components)."""


def zoo_mesh(name: str, **kwargs) -> MeshArrays:
    """The zoo shape ``name`` (a key of :data:`ZOO`), built with ``kwargs`` (``n``,
    ``jitter``, ``seed``, ``relief``).

    >>> v, f = zoo_mesh("coarse")
    >>> v.shape, f.shape, v.dtype, f.dtype
    ((1002, 3), (2000, 3), dtype('float64'), dtype('int64'))
    >>> len(zoo_mesh("coarse", n=4000)[0]), len(zoo_mesh("coarse", jitter=0.3, seed=1)[0])
    (4002, 1002)
    """
    try:
        fun = ZOO[name]
    except KeyError:
        raise ValueError(f"unknown zoo shape {name!r}; known: {', '.join(ZOO)}") from None
    return fun(**kwargs)
