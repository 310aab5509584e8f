"""Quantization lands on a 2**bits grid over the bounding box."""

import numpy as np
import pytest

from jaxmark.attacks.quantization import quantization, quantization_grid


@pytest.mark.parametrize("bits", [11, 10, 9, 8, 7])
def test_on_grid(bits, bumpy_sphere):
    v, f = bumpy_sphere
    w, g = quantization(v, f, bits=bits)
    np.testing.assert_array_equal(g, f)
    lo, step = quantization_grid(v, bits)
    k = (w - lo) / step
    np.testing.assert_allclose(k, np.rint(k), atol=1e-6)
    assert k.min() > -1e-6 and k.max() < 2**bits - 1 + 1e-6
    assert np.all(np.abs(w - v) <= step / 2 + 1e-12)
    for axis in range(3):
        assert len(np.unique(np.rint(k[:, axis]))) <= 2**bits
    np.testing.assert_allclose(w.min(axis=0), v.min(axis=0), atol=1e-12)
    np.testing.assert_allclose(w.max(axis=0), v.max(axis=0), atol=1e-12)
    again, _ = quantization(w, g, bits=bits)
    np.testing.assert_allclose(again, w, atol=1e-12)


def test_error_shrinks_with_bits(bumpy_sphere):
    v, f = bumpy_sphere
    errors = [np.abs(quantization(v, f, bits=b)[0] - v).max() for b in (7, 8, 9, 10, 11)]
    assert all(b < a for a, b in zip(errors, errors[1:], strict=False))
    # 7 bits on a unit-size sphere: a real change, but below one step.
    assert errors[0] > 1e-3


def test_flat_axis(grid):
    v, f = grid
    w, _ = quantization(v, f, bits=3)
    np.testing.assert_array_equal(w[:, 2], v[:, 2])
    assert len(np.unique(w[:, 0])) == 8
