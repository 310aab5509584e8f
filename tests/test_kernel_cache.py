"""jaxmark.kernel_cache: a kernel read from disk gives jax.jit's result to the bit without
tracing; what it cannot take runs as jax.jit; a bad entry never makes a call fail.

A new kernel object of the same function stands in for a new process (it holds nothing in
memory); ``tests/test_cold_start.py`` runs real new processes.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxmark import kernel_cache
from jaxmark.kernel_cache import kernel

TRACES = []


def _body(x, scale, n):
    """A kernel body with a static int: counts its traces."""
    TRACES.append(n)
    y = jnp.sin(x) * scale
    for _ in range(n):
        y = jnp.cumsum(y) / (1.0 + jnp.arange(y.shape[0]))
    return {"y": y, "s": jnp.sum(y * x)}


@pytest.fixture
def folder(tmp_path):
    before = dict(kernel_cache._state)
    kernel_cache.set_folder(tmp_path / "exe")
    yield tmp_path / "exe"
    kernel_cache._state.clear()
    kernel_cache._state.update(before)


def _kernel():
    return kernel(_body, static_argnums=(2,))


def test_an_executable_read_from_disk_is_jits_result_without_tracing(folder):
    x = np.linspace(-1.0, 2.0, 37)
    plain = jax.jit(_body, static_argnums=(2,))(x, 0.5, 3)
    first = _kernel()(x, 0.5, 3)
    files = list(folder.iterdir())
    assert len(files) == 1 and files[0].name.startswith("_body-")
    TRACES.clear()
    second = _kernel()(x, 0.5, 3)  # a new kernel: nothing in memory, the file read
    assert TRACES == []
    for out in (first, second):
        for k in plain:
            assert np.asarray(out[k]).tobytes() == np.asarray(plain[k]).tobytes()
    # Another static value or shape is another entry (and is traced).
    _kernel()(x[:20], 0.5, 3)
    _kernel()(x, 0.5, 2)
    assert len(list(folder.iterdir())) == 3 and sorted(TRACES) == [2, 3]


def test_transformations_and_odd_arguments_run_as_jit(folder):
    k = _kernel()
    x = np.linspace(0.1, 1.0, 8)

    def loss(x):
        return k(x, 2.0, 2)["s"]

    def loss_jit(x):
        return jax.jit(_body, static_argnums=(2,))(x, 2.0, 2)["s"]

    np.testing.assert_array_equal(jax.grad(loss)(x), jax.grad(loss_jit)(x))
    batched = jax.vmap(lambda r: k(r, 2.0, 2)["s"])(np.stack([x, 2 * x]))
    np.testing.assert_allclose(batched, [loss_jit(x), loss_jit(2 * x)], rtol=1e-14)
    assert not folder.exists()  # tracers: nothing was compiled by the cache
    with pytest.raises(ValueError, match="Non-hashable static"):  # jax.jit's own error
        k(x, 2.0, [2])
    assert not folder.exists()


def test_a_bad_entry_is_replaced_and_the_call_succeeds(folder):
    x = np.linspace(-1.0, 1.0, 16)
    want = np.asarray(_kernel()(x, 1.5, 1)["y"])
    (entry,) = folder.iterdir()
    entry.write_bytes(b"not an executable")
    got = np.asarray(_kernel()(x, 1.5, 1)["y"])
    assert got.tobytes() == want.tobytes()
    (again,) = folder.iterdir()
    assert again.read_bytes() != b"not an executable"  # compiled anew and written


def test_no_folder_is_plain_jit(tmp_path):
    before = dict(kernel_cache._state)
    kernel_cache.set_folder(None)
    try:
        x = np.arange(5.0)
        out = _kernel()(x, 1.0, 1)
        np.testing.assert_array_equal(out["y"], jax.jit(_body, static_argnums=(2,))(x, 1.0, 1)["y"])
    finally:
        kernel_cache._state.clear()
        kernel_cache._state.update(before)


def test_static_argnames_given_positionally_or_under_jit(folder):
    """static_argnames alone makes those arguments static wherever they are passed (as
    jax.jit: the numbers follow from the names), also under an enclosing jit."""
    k = kernel(_body, static_argnames=("n",))
    x = np.linspace(0.0, 1.0, 9)
    want = jax.jit(_body, static_argnums=(2,))(x, 3.0, 2)["s"]
    assert np.asarray(k(x, 3.0, 2)["s"]).tobytes() == np.asarray(want).tobytes()
    assert np.asarray(k(x, 3.0, n=2)["s"]).tobytes() == np.asarray(want).tobytes()
    outer = jax.jit(lambda x: k(x, 3.0, 2)["s"])(x)
    np.testing.assert_allclose(outer, want, rtol=1e-14)
