"""The patch window of the layout (steps 3-4 of :mod:`jaxmark.scheme.surface.layout`)
for many candidates at once.

A window is a Gaussian-weighted integral over the surface around a point: its
weighted mean position, its vector area, and from them the next centre on the
candidate's line. At the layout's larger scales a window holds most of the mesh
(the bunny's: 53k-69k of its 69k faces), so one window is a pass over every
quadrature point of the mesh. One window at a time, that pass is bound by memory
(the points' coordinates, 12 MB on the bunny, read several times per step: 10-15
ms a window on the 2-core machine). Here the faces are sorted along a Morton
curve and cut into chunks of ``CHUNK_FACES``, and one jitted pass evaluates a
batch of windows against each chunk while it is in cache: small matrix products
per chunk (the squared distances, then the weighted sums of position, area and
normal; the area weight rides in the exponent), 3-6 ms a window (both steps)
in batches of 16. Chunks whose centroids all lie beyond every window's
reach are skipped.

The weights are the layout's exactly: exp(-|p - c|^2 / 2 s^2) times each rule
point's area weight, over the faces whose centroid lies within the window's
reach of the first centre (the ball :meth:`Surface.ball` gives). The squared
distances are expanded (|p|^2 + |c|^2 - 2 p . c, for the matrix products) and the
sums run in another order, so the steps agree with the direct sums to rounding
(1e-12 in ``tests/scheme/test_surface.py``), not to the bit."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxmark.kernel_cache import kernel
from jaxmark.scheme.sampling import RULE_POINTS, RULE_WEIGHTS

CHUNK_FACES = 512
"""Faces per chunk of the window table (3,584 rule points)."""
WINDOW_BATCH = 16
"""Windows per call: the layout evaluates candidates speculatively in batches this
size (padded), so that one pass over the surface serves many windows."""
FAR = 1e6
"""The centroid of a padding face: beyond any window's reach."""


def morton_order(points: np.ndarray) -> np.ndarray:
    """The order of points (n, 3) along a Morton (Z-order) curve of their bounding
    box at 2^10 cells an axis: nearby points end up in the same chunks."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    lo, hi = points.min(axis=0), points.max(axis=0)
    cell = np.floor((points - lo) / np.maximum(hi - lo, 1e-300) * 1023.999).astype(np.uint64)
    code = np.zeros(len(points), dtype=np.uint64)
    for bit in range(10):
        for axis in range(3):
            code |= ((cell[:, axis] >> np.uint64(bit)) & np.uint64(1)) << np.uint64(3 * bit + axis)
    return np.argsort(code, kind="stable")


class WindowTable:
    """The surface's rule points, sorted along a Morton curve and cut into chunks:
    per chunk the points (P, 3) with a fourth coordinate 1, their squared norms and
    log area weights (P,), the
    faces' centroids (F, 3), their squared norms (F,) and unit normals (F, 3),
    P = 7 F. The chunks after the last real one hold only padding (beyond every
    reach, zero area).

    vertices (n, 3), faces (m, 3) and the faces' centroids (m, 3) (those of
    :class:`~jaxmark.scheme.surface.layout.Surface`): the table is built on the device
    from the vertices and the faces in Morton order (the same quantities as the
    Surface's per-face data, to rounding), so that only the face indices are sorted
    and copied on the host (copying the sorted rule points there took 0.6 s of an
    igea detection)."""

    def __init__(self, vertices, faces, centroid):
        m = len(faces)
        order = morton_order(centroid)
        self.n_chunks = max(1, -(-m // CHUNK_FACES))
        starts = np.arange(0, max(m, 1), CHUNK_FACES)
        real = centroid[order] if m else np.zeros((1, 3))
        self.lo = np.minimum.reduceat(real, starts, axis=0)  # each chunk's centroid box
        self.hi = np.maximum.reduceat(real, starts, axis=0)
        # Chunks allocated: a bucketed count (padding after the last real chunk), so
        # that meshes of many sizes share the compiled kernels; the vertices likewise,
        # padded with far points. A padding face has its three corners at a far point:
        # zero area, beyond every reach.
        self.n_alloc = padded_count(self.n_chunks + 1, 2)
        n = len(vertices)
        v = np.full((padded_count(n + 1, 1024), 3), FAR)
        v[:n] = vertices
        f = np.full((self.n_alloc * CHUNK_FACES, 3), n, dtype=np.int32)
        f[:m] = faces[order]
        self._device = _table(v, f)

    def chunks(self, c0: np.ndarray, reach: np.ndarray):
        """(indices (C,), count): the chunks whose centroids' box comes within reach
        (B,) of any of the first centres c0 (B, 3), in ascending order, first; the
        array has one entry per allocated chunk (the rest name a padding chunk)."""
        gap = np.maximum(np.maximum(self.lo[None] - c0[:, None], c0[:, None] - self.hi[None]), 0)
        near = ((gap * gap).sum(axis=2) <= (reach[:, None] ** 2)).any(axis=0)
        idx = np.flatnonzero(near)
        out = np.full(self.n_alloc, self.n_chunks, dtype=np.int32)
        out[: len(idx)] = idx
        return out, len(idx)

    def steps(self, c0, point, direction, s, reach, n_steps: int):
        """The layout's centre steps for B windows (each row: first centre c0 (3,),
        key point (3,), unit line direction (3,), width s, reach): per window and
        step, (coherence |int w n dA| / (2 pi s^2), cosine of the line with the unit
        mean normal nu, nu, the next centre), as numpy arrays (B, S), (B, S),
        (B, S, 3), (B, S, 3). Rows are padded to ``WINDOW_BATCH`` (one compiled
        shape per chunk bucket)."""
        c0 = np.asarray(c0, dtype=np.float64).reshape(-1, 3)
        b = len(c0)
        rows = max(WINDOW_BATCH, -(-b // WINDOW_BATCH) * WINDOW_BATCH)
        args = [np.asarray(a, dtype=np.float64) for a in (c0, point, direction, s, reach)]
        args = [np.concatenate([a, np.repeat(a[:1], rows - b, axis=0)]) for a in args]
        idx, n = self.chunks(args[0][:b], args[4][:b])
        out = _window_steps(*self._device, jnp.asarray(idx), n, *args, n_steps=n_steps)
        return tuple(np.asarray(t)[:b] for t in out)


def padded_count(n: int, smallest: int) -> int:
    """The least of ``smallest`` x 1, 1.5, 2, 3, 4, 6, ... (``smallest`` a power of two)
    at least n: padding under 50% and two compiled shapes per doubling. The window
    table's chunks and the frame derivative's supports are padded so."""
    m = smallest
    while m < n:
        m = m * 3 // 2 if m % 3 else m * 4 // 3  # 2^i -> 3 2^(i-1) -> 2^(i+1)
    return m


@kernel
def _table(vertices, faces):
    """The chunked arrays of :class:`WindowTable` from the (padded) vertices and the
    faces in Morton order (padded to a whole number of chunks), on the device in one
    pass: the faces' corners, areas, unit normals and centroids, and the 7-point
    rule's points and area weights, as :class:`~jaxmark.scheme.surface.layout.Surface`
    computes them."""
    n_chunks = faces.shape[0] // CHUNK_FACES
    tri = vertices[faces]  # (T, 3, 3)
    cross = jnp.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    dbl = jnp.linalg.norm(cross, axis=1)
    normal = jnp.where(dbl[:, None] > 0, cross / jnp.where(dbl > 0, dbl, 1.0)[:, None], 0.0)
    centroid = (tri[:, 0] + tri[:, 1] + tri[:, 2]) / 3.0
    points = jnp.einsum("kj,fjd->fkd", RULE_POINTS, tri)  # (T, 7, 3)
    area = (0.5 * dbl)[:, None] * RULE_WEIGHTS[None, :]  # (T, 7)
    cen = centroid.reshape(n_chunks, CHUNK_FACES, 3)
    x = points.reshape(n_chunks, CHUNK_FACES * 7, 3)
    area = area.reshape(n_chunks, CHUNK_FACES * 7)
    log_area = jnp.where(area > 0, jnp.log(jnp.where(area > 0, area, 1.0)), -jnp.inf)
    nrm = normal.reshape(n_chunks, CHUNK_FACES, 3)
    x1 = jnp.concatenate([x, jnp.ones(x.shape[:2] + (1,))], axis=2)
    return x1, jnp.sum(x * x, axis=2), log_area, cen, jnp.sum(cen * cen, axis=2), nrm


@partial(kernel, static_argnames="n_steps")
def _window_steps(x1, sq, log_area, cen, csq, nrm, idx, n, c0, point, r, s, reach, n_steps):
    """See :meth:`WindowTable.steps` and :func:`_table` for the arrays; the first n of
    idx are the chunks to visit (a loop of dynamic length: no padded chunk costs a
    pass); rows (B, ...). A row's sum does
    not depend on the other rows: a chunk beyond its reach adds exact zeros."""
    inv = 1.0 / (2.0 * s * s)
    mask_d = jnp.sum(c0 * c0, axis=1)[:, None]
    reach2 = (reach * reach)[:, None]

    b = c0.shape[0]

    def sums(c):
        cc = jnp.sum(c * c, axis=1)[:, None]

        def body(j, acc):
            i = idx[j]
            inside = csq[i][None] + mask_d - 2.0 * c0 @ cen[i].T <= reach2  # (B, F)
            d2 = sq[i][None] + cc - 2.0 * c @ x1[i][:, :3].T  # (B, P)
            # Gaussian x area weight; a face beyond the reach gets exp(-inf) = 0 exactly
            # (the same values as masking after the exp, one pass fewer over (B, P)).
            e = (log_area[i][None] - d2 * inv[:, None]).reshape(b, -1, 7)
            w = jnp.exp(e + jnp.where(inside, 0.0, -jnp.inf)[:, :, None])  # (B, F, 7)
            per_face = w.sum(axis=2)  # (B, F)
            return acc + jnp.concatenate([w.reshape(b, -1) @ x1[i], per_face @ nrm[i]], axis=1)

        return jax.lax.fori_loop(0, n, body, jnp.zeros((c.shape[0], 7)))

    out = []
    c = c0
    for _ in range(n_steps):
        f = sums(c)
        mean, nvec = f[:, :3] / f[:, 3:4], f[:, 4:]  # sums of w (x, y, z, 1) and w n
        norm = jnp.linalg.norm(nvec, axis=1)
        nu = nvec / norm[:, None]
        cos_a = jnp.sum(r * nu, axis=1)
        c = point + (jnp.sum((mean - point) * nu, axis=1) / cos_a)[:, None] * r
        out.append((norm / (2.0 * jnp.pi * s * s), cos_a, nu, c))
    return tuple(jnp.stack(t, axis=1) for t in zip(*out, strict=True))
