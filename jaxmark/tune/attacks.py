"""Differentiable versions of the attacks of :mod:`jaxmark.attacks`, for the tuner.

Each is a JAX function of the vertex positions (connectivity unchanged), checked
against the exact attack (tests/tune/test_tune_attacks.py):

* :func:`uniform_noise`, :func:`liris_noise`: a reparameterized random
  displacement, ``x + R(x) * draw``. The draw is independent of x; ``R`` (the
  noise radius, from the largest distance to the surface centroid, or the mean
  distance to the vertex mean) is differentiated. :func:`noise_draw` and
  :func:`liris_noise_draw` make the draw from a numpy seed with exactly the calls
  of the exact attack, so that the two give the same output for the same seed;
  :func:`noise_draw_jax` draws the same distribution from a JAX key (in jitted
  loops).
* :class:`LinearSmoothing`: Taubin (paper attacks E-G) and Laplacian (LIRIS)
  smoothing as a sparse linear operator: ``x <- x + f (L x)`` for each factor f,
  with ``L = mask (W - I)`` the umbrella Laplacian (W the uniform one-ring mean,
  rows of frozen vertices zero), a BCOO product. Deterministic: same output as
  the exact attack.
* :func:`similarity`, :func:`similarity_draw`: ``s R (x - c) + c + t`` about the
  vertex mean; the draw reproduces :func:`jaxmark.attacks.random_similarity`
  for a seed (the translation is in units of the mesh radius, computed from x).
* :func:`quantization`: coordinate rounding on the bounding-box grid with a
  straight-through estimator: the value is the exact attack's, the derivative is
  the identity.

:class:`DiffAttack` bundles one of these with its parameters for a mesh (a pytree,
to pass to jitted functions), and :func:`paper_attack` builds the paper's
differentiable attacks (Table I, A-G, each followed by a random similarity).
Simplification (H-K) changes the connectivity and has no differentiable form here.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from jaxmark.attacks import boundary_vertex_mask, umbrella_matrix
from jaxmark.attacks.smoothing import taubin_mu
from jaxmark.tune._linear import bcoo

__all__ = [
    "DIFFERENTIABLE_PAPER_ATTACKS",
    "DiffAttack",
    "LinearSmoothing",
    "NoiseDraw",
    "SimilarityDraw",
    "liris_noise",
    "liris_noise_draw",
    "noise_draw",
    "noise_draw_jax",
    "paper_attack",
    "quantization",
    "similarity",
    "similarity_draw",
    "surface_centroid",
    "uniform_noise",
]


def surface_centroid(x, faces):
    """Area-weighted centre of the faces' barycentres (as the exact attacks compute it)."""
    t = x[faces]
    cross = jnp.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    a = 0.5 * jnp.sqrt(jnp.sum(cross * cross, axis=1))
    return (a[:, None] * jnp.mean(t, axis=1)).sum(axis=0) / jnp.sum(a)


# ---------------------------------------------------------------------------
# Noise
# ---------------------------------------------------------------------------


class NoiseDraw(NamedTuple):
    """Unit displacements (n, 3): the noise is ``R * offsets`` for the radius R."""

    offsets: jax.Array


def noise_draw(n: int, seed: int) -> NoiseDraw:
    """The draw of :func:`jaxmark.attacks.uniform_noise` for ``seed`` (same rng calls)."""
    rng = np.random.default_rng(seed)
    direction = rng.standard_normal((n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    length = np.cbrt(rng.uniform(0.0, 1.0, n))
    return NoiseDraw(jnp.asarray(length[:, None] * direction))


def noise_draw_jax(key, n: int) -> NoiseDraw:
    """The same distribution (uniform in the unit ball) from a JAX key."""
    k1, k2 = jax.random.split(key)
    d = jax.random.normal(k1, (n, 3))
    d = d / jnp.linalg.norm(d, axis=1, keepdims=True)
    return NoiseDraw(jnp.cbrt(jax.random.uniform(k2, (n,)))[:, None] * d)


def uniform_noise(x, faces, percent, draw: NoiseDraw):
    """Paper noise of ``percent`` % (attacks B-D) with a given draw; differentiable in x."""
    c = surface_centroid(x, faces)
    radius = percent / 100.0 * jnp.sqrt(jnp.max(jnp.sum((x - c) ** 2, axis=1)))
    return x + radius * draw.offsets


def liris_noise_draw(n: int, seed: int) -> NoiseDraw:
    """The draw of :func:`jaxmark.attacks.liris_noise` (per coordinate uniform in [-1, 1])."""
    rng = np.random.default_rng(seed)
    return NoiseDraw(jnp.asarray(rng.uniform(-1.0, 1.0, (n, 3))))


def liris_noise(x, intensity, draw: NoiseDraw, frozen=None):
    """LIRIS noise: amplitude ``intensity`` % of the mean distance to the vertex mean;
    rows where ``frozen`` (n,) is True (boundary vertices) are not moved."""
    amp = intensity / 100.0 * jnp.mean(jnp.linalg.norm(x - jnp.mean(x, axis=0), axis=1))
    d = amp * draw.offsets
    if frozen is not None:
        d = jnp.where(jnp.asarray(frozen)[:, None], 0.0, d)
    return x + d


# ---------------------------------------------------------------------------
# Smoothing
# ---------------------------------------------------------------------------


@jax.tree_util.register_pytree_node_class
class LinearSmoothing:
    """x <- x + f (L x) for each factor f; L = mask (W - I) as a BCOO (n, n)."""

    def __init__(self, laplacian, factors):
        self.laplacian = laplacian
        self.factors = tuple(float(f) for f in factors)

    @staticmethod
    def _laplacian(faces, n_vertices, keep_boundary):
        w, valence = umbrella_matrix(np.asarray(faces), n_vertices)
        frozen = valence == 0
        if keep_boundary:
            frozen |= boundary_vertex_mask(np.asarray(faces), n_vertices)
        move = sp.diags((~frozen).astype(np.float64))
        return bcoo(move @ (w - sp.eye(n_vertices)))

    @classmethod
    def taubin(cls, faces, n_vertices, iterations, lambda_=0.6, k_pb=0.1, keep_boundary=False):
        """Taubin lambda|mu smoothing as :func:`jaxmark.attacks.taubin_smoothing`."""
        mu = taubin_mu(lambda_, k_pb)
        lap = cls._laplacian(faces, n_vertices, keep_boundary)
        return cls(lap, [lambda_, mu] * int(iterations))

    @classmethod
    def laplacian(cls, faces, n_vertices, iterations, lambda_=0.1, keep_boundary=True):
        """Laplacian smoothing as :func:`jaxmark.attacks.laplacian_smoothing`."""
        lap = cls._laplacian(faces, n_vertices, keep_boundary)
        return cls(lap, [lambda_] * int(iterations))

    def tree_flatten(self):
        return (self.laplacian,), self.factors

    @classmethod
    def tree_unflatten(cls, factors, children):
        return cls(children[0], factors)

    def __call__(self, x):
        if not self.factors:
            return x
        lap = self.laplacian

        def body(y, f):
            return y + f * (lap @ y), None

        y, _ = jax.lax.scan(body, x, jnp.asarray(self.factors))
        return y


# ---------------------------------------------------------------------------
# Similarity and quantization
# ---------------------------------------------------------------------------


class SimilarityDraw(NamedTuple):
    """rotation (3, 3), scale (), translation in units of the mesh radius (3,)."""

    rotation: jax.Array
    scale: jax.Array
    translation: jax.Array


def _quaternion_matrix(q):
    q = q / jnp.linalg.norm(q)
    w, x, y, z = q[0], q[1], q[2], q[3]
    return jnp.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def similarity_draw(seed: int, scale_range=(0.5, 2.0), translation_range=1.0) -> SimilarityDraw:
    """The draw of :func:`jaxmark.attacks.random_similarity` for ``seed`` (same rng calls)."""
    rng = np.random.default_rng(seed)
    q = rng.standard_normal(4)
    s = rng.uniform(*scale_range)
    t = rng.uniform(-1.0, 1.0, 3) * translation_range
    return SimilarityDraw(_quaternion_matrix(jnp.asarray(q)), jnp.asarray(s), jnp.asarray(t))


def similarity_draw_jax(key, scale_range=(0.5, 2.0), translation_range=1.0) -> SimilarityDraw:
    """The same distribution from a JAX key."""
    k1, k2, k3 = jax.random.split(key, 3)
    q = jax.random.normal(k1, (4,))
    s = jax.random.uniform(k2, (), minval=scale_range[0], maxval=scale_range[1])
    t = jax.random.uniform(k3, (3,), minval=-1.0, maxval=1.0) * translation_range
    return SimilarityDraw(_quaternion_matrix(q), s, t)


def similarity(x, faces, draw: SimilarityDraw):
    """``s R (x - m) + m + t r`` with m the vertex mean, r the largest distance of a
    vertex from the surface centroid (as :func:`jaxmark.attacks.random_similarity`)."""
    m = jnp.mean(x, axis=0)
    c = surface_centroid(x, faces)
    radius = jnp.sqrt(jnp.max(jnp.sum((x - c) ** 2, axis=1)))
    return draw.scale * (x - m) @ draw.rotation.T + m + draw.translation * radius


def quantization(x, bits: int):
    """Bounding-box grid rounding (:func:`jaxmark.attacks.quantization`), straight-through."""
    lo = jnp.min(x, axis=0)
    extent = jnp.max(x, axis=0) - lo
    step = jnp.where(extent > 0, extent / (2**bits - 1), 1.0)
    q = jnp.clip(jnp.rint((x - lo) / step), 0, 2**bits - 1)
    exact = lo + q * step
    return x + jax.lax.stop_gradient(exact - x)


# ---------------------------------------------------------------------------
# Attack specs for the tuner
# ---------------------------------------------------------------------------


@jax.tree_util.register_pytree_node_class
class DiffAttack:
    """One differentiable attack on one connectivity: ``attack(x, key) -> x'``.

    ``kind``: "noise" (``level`` = percent), "liris_noise" (intensity), "smoothing"
    (``operator`` a :class:`LinearSmoothing`), "quantization" (``level`` = bits),
    "identity"; ``then_similarity``: end with a random similarity. Random parts
    are drawn from ``key`` (a JAX PRNG key).
    """

    def __init__(self, name, kind, level, operator, faces, frozen, then_similarity):
        self.name = name
        self.kind = kind
        self.level = level
        self.operator = operator
        self.faces = faces
        self.frozen = frozen
        self.then_similarity = then_similarity

    def tree_flatten(self):
        return (self.operator, self.faces, self.frozen), (
            self.name, self.kind, self.level, self.then_similarity,
        )  # fmt: skip

    @classmethod
    def tree_unflatten(cls, aux, children):
        name, kind, level, then_sim = aux
        return cls(name, kind, level, children[0], children[1], children[2], then_sim)

    @property
    def random(self) -> bool:
        return self.kind in ("noise", "liris_noise") or self.then_similarity

    def __call__(self, x, key):
        k1, k2 = jax.random.split(key)
        n = x.shape[0]
        if self.kind == "noise":
            x = uniform_noise(x, self.faces, self.level, noise_draw_jax(k1, n))
        elif self.kind == "liris_noise":
            d = NoiseDraw(jax.random.uniform(k1, (n, 3), minval=-1.0, maxval=1.0))
            x = liris_noise(x, self.level, d, self.frozen)
        elif self.kind == "smoothing":
            x = self.operator(x)
        elif self.kind == "quantization":
            x = quantization(x, int(self.level))
        elif self.kind != "identity":
            raise ValueError(f"unknown attack kind {self.kind!r}")
        if self.then_similarity:
            x = similarity(x, self.faces, similarity_draw_jax(k2))
        return x


DIFFERENTIABLE_PAPER_ATTACKS = {
    "A_similarity": ("identity", None),
    "B_noise_0.3": ("noise", 0.3),
    "C_noise_0.7": ("noise", 0.7),
    "D_noise_0.9": ("noise", 0.9),
    "E_taubin_2": ("taubin", 2),
    "F_taubin_5": ("taubin", 5),
    "G_taubin_12": ("taubin", 12),
}


def paper_attack(name: str, faces, n_vertices: int, similarity: bool = True) -> DiffAttack:
    """A differentiable attack by name: the paper's A-G (:data:`DIFFERENTIABLE_PAPER_ATTACKS`),
    or ``noise_X`` (percent X), ``taubin_N``, ``laplacian_N``, ``quantization_B``."""
    faces_j = jnp.asarray(np.asarray(faces, dtype=np.int64))
    if name in DIFFERENTIABLE_PAPER_ATTACKS:
        kind, level = DIFFERENTIABLE_PAPER_ATTACKS[name]
    else:
        head, _, tail = name.rpartition("_")
        if head not in ("noise", "taubin", "laplacian", "quantization", "liris_noise"):
            known = sorted(DIFFERENTIABLE_PAPER_ATTACKS)
            raise KeyError(
                f"no differentiable attack {name!r}; known: {known} or noise_X, taubin_N, "
                "laplacian_N, liris_noise_X, quantization_B (simplification has none)"
            )
        kind, level = head, float(tail)
    operator, frozen = None, None
    if kind == "taubin":
        operator = LinearSmoothing.taubin(faces, n_vertices, int(level))
        kind = "smoothing"
    elif kind == "laplacian":
        operator = LinearSmoothing.laplacian(faces, n_vertices, int(level))
        kind = "smoothing"
    elif kind == "liris_noise":
        frozen = jnp.asarray(boundary_vertex_mask(np.asarray(faces), n_vertices))
    return DiffAttack(name, kind, level, operator, faces_j, frozen, bool(similarity))
