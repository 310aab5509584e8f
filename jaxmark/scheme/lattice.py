"""Quantisation lattice and pseudo-multiplicative embedding rule (paper eqs 42-50, App. B).

Konstantinides et al., IEEE TMM 2009, Section IV.D. For every coefficient
(n, m) there is a strength ``c`` in (0, 1) and a threshold ``t_min > 0``:

* cell edges (eq. 42)       d^0 = t_min,  d^j = d^{j-1} (1 + c) / (1 - c),
  i.e. in closed form       d^j = t_min * exp(j * L),  L = log((1 + c) / (1 - c));
* partition (eq. 43)        P^0 = [0, d^0),  P^j = [d^{j-1}, d^j)  (j >= 1);
* lattice points (eq. 44)   q^j = d^j (1 - c), with d^j - q^j = q^{j+1} - d^j
  (eq. 45): every edge d^j is the mid-point of [q^j, q^{j+1}], so Q below
  rounds to the nearest lattice point; q^j lies inside P^j (eq. 47), at
  relative distance c below d^j and (1 + c) above d^{j-1};
* quantiser (eq. 46)        Q[z] = z for |z| in P^0, sign(z) q^j for |z| in P^j;
* embedding (eq. 49)        wu = Q[u (1 - c w)] / (1 - c w),  w in [-1, 1];
* property (eq. 50)         Q[wu (1 - c w)] = wu (1 - c w) = Q[u (1 - c w)].

Conventions used here (and by the detector in :mod:`jaxmark.scheme.statistics`):

* The edges are ALWAYS computed by :func:`cell_edge` (``t_min * exp(j * L)``
  with ``L = log1p(c) - log1p(-c)``), never by repeated multiplication, so the
  partition is one fixed set of float64 numbers. :func:`lattice_index` takes a
  logarithm (closed form, j = floor(log(|z| / t_min) / L) + 1) and then checks
  the result against those two edges, moving it by one cell where the
  logarithm's round-off put it on the wrong side. Hence ``d^{j-1} <= |z| <
  d^j`` holds exactly in float64 for the returned j, a value exactly on an
  edge ``d^j`` belongs to cell j + 1 (half-open cells, eq. 43), and
  Q[q^j] = q^j holds bit for bit for every j >= 1 (eq. 48).
* "Bit for bit" holds for one compiled function. XLA may compile the same
  expression differently elsewhere (folding ``log(t_min)`` of a constant
  t_min at compile time, other fusions), which can move a q^j by one ulp
  between, say, an embedding and a detection jitted apart: the cell index is
  unaffected (q^j sits a relative distance c from both edges) and D moves by
  about 1e-15.
* |z| = t_min exactly is in P^1 (moved); the largest float below t_min is in
  P^0 (left alone). The paper's prose says "|u| <= t_min is excluded", its
  eq. 43 says P^0 = [0, t_min): eq. 43 is followed.
* Non-finite inputs: :func:`lattice_index` returns -1 and :func:`quantize`
  returns them unchanged.

All functions are jitted, broadcast ``z``, ``c`` and ``t_min`` against each
other (any shapes numpy broadcasting accepts) and work in float64.
"""

from __future__ import annotations

import jax.numpy as jnp

from jaxmark.kernel_cache import kernel

__all__ = [
    "log_ratio",
    "cell_edge",
    "lattice_point",
    "lattice_index",
    "quantize",
    "embed_coefficients",
]


def _f64(x):
    return jnp.asarray(x, dtype=jnp.float64)


@kernel
def log_ratio(c):
    """L = log((1 + c) / (1 - c)), the width of one cell in log scale (eq. 42).

    Shape: that of ``c``. Computed as ``log1p(c) - log1p(-c)`` (accurate for small c).
    """
    c = _f64(c)
    return jnp.log1p(c) - jnp.log1p(-c)


@kernel
def cell_edge(j, c, t_min):
    """d^j = t_min ((1 + c) / (1 - c))^j (eq. 42), for integer j >= 0 (any float j works).

    Shapes: ``j``, ``c``, ``t_min`` broadcast together. d^0 is exactly ``t_min``.
    """
    return _f64(t_min) * jnp.exp(_f64(j) * log_ratio(c))


@kernel
def lattice_point(j, c, t_min):
    """q^j = d^j (1 - c) (eq. 44). Shapes broadcast as in :func:`cell_edge`."""
    return cell_edge(j, c, t_min) * (1.0 - _f64(c))


@kernel
def lattice_index(z_abs, c, t_min):
    """Index j of the cell P^j that holds ``|z_abs|`` (eq. 43), in closed form.

    j = 0 for |z| < t_min, else j = floor(log(|z| / t_min) / L) + 1, corrected by
    at most one cell each way so that ``cell_edge(j-1) <= |z| < cell_edge(j)``
    holds exactly (see the module docstring). Returns int64 with the broadcast
    shape of the inputs; -1 where ``z_abs`` is not finite.
    """
    a = jnp.abs(_f64(z_abs))
    c = _f64(c)
    t = _f64(t_min)
    finite = jnp.isfinite(a)
    above = (a >= t) & finite
    safe_a = jnp.where(above, a, t)
    y = (jnp.log(safe_a) - jnp.log(t)) / log_ratio(c)
    j = jnp.floor(y) + 1.0
    j = jnp.maximum(j, 1.0)
    # Round-off guard: compare with the two edges that define the cell.
    j = j - (safe_a < cell_edge(j - 1.0, c, t)).astype(j.dtype)
    j = j + (safe_a >= cell_edge(j, c, t)).astype(j.dtype)
    j = jnp.maximum(j, 1.0)
    j = jnp.where(above, j, 0.0)
    j = jnp.where(finite, j, -1.0)
    return j.astype(jnp.int64)


@kernel
def quantize(z, c, t_min):
    """Q[z] of eq. 46: identity on |z| < t_min, else sign(z) * q^j with |z| in P^j.

    Shapes broadcast; float64 out. Non-finite values pass through unchanged.
    """
    z = _f64(z)
    c = _f64(c)
    t = _f64(t_min)
    a = jnp.abs(z)
    j = lattice_index(a, c, t)
    q = lattice_point(j, c, t)
    moved = j >= 1
    return jnp.where(moved, jnp.where(z < 0, -q, q), z)


@kernel
def embed_coefficients(u, w, c, t_min, mask=None):
    """Watermark coefficients by eq. 49: wu = Q[u (1 - c w)] / (1 - c w).

    Args:
      u: original coefficients, any shape (e.g. (K, n_coef)).
      w: watermark in [-1, 1], broadcastable to ``u``.
      c: strengths in (0, 1), broadcastable to ``u``.
      t_min: threshold > 0, broadcastable.
      mask: optional boolean, broadcastable to ``u``: entries where it is False
        (e.g. the n+m odd and (0,0) slots of the package layout, see
        :func:`jaxmark.scheme.keys.watermark_mask`) are returned unchanged and
        reported as not moved.

    Returns:
      (wu, moved): ``wu`` float64 of the broadcast shape, and a boolean mask of
      the coefficients that were quantised, |u (1 - c w)| >= t_min. Where
      ``moved`` is False, ``wu`` equals ``u`` up to the round-off of
      ``(u s) / s`` (one ulp). Without ``mask`` every entry is treated as a
      watermarked one: a slot with w = 0 (s = 1) is still quantised when
      |u| >= t_min, so pass ``mask`` to keep the DC and n+m odd slots intact.
    """
    u = _f64(u)
    s = 1.0 - _f64(c) * _f64(w)
    x = u * s
    moved = (jnp.abs(x) >= _f64(t_min)) & jnp.isfinite(x)
    wu = quantize(x, c, t_min) / s
    if mask is not None:
        mask = jnp.asarray(mask, dtype=bool)
        moved = moved & mask
        wu = jnp.where(mask, wu, u)
    return wu, moved
