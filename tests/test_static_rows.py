"""snake_mjx/solver/static_rows.py: rows written at static indices (as slices of the parts, or
the scatter itself where they run in many blocks) equal the scatters they replace, bit for bit, and bad
indices are refused."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from snake_mjx.solver.static_rows import place, set_rows


def test_set_rows_equals_the_scatter():
    rng = np.random.default_rng(0)
    base = jnp.asarray(rng.normal(size=(9, 2, 3)), jnp.float32)
    index = np.array([7, 0, 4])
    values = jnp.asarray(rng.normal(size=(3, 2, 3)), jnp.float32)
    got = jax.jit(lambda b, v: set_rows(b, index, v))(base, values)
    np.testing.assert_array_equal(got, base.at[index].set(values))
    flat = jax.jit(lambda b, v: set_rows(b, index, v))(base[:, 0, 0], values[:, 0, 0])  # vectors too
    np.testing.assert_array_equal(flat, base[:, 0, 0].at[index].set(values[:, 0, 0]))


def test_place_equals_zeros_then_scatters():
    rng = np.random.default_rng(1)
    a, b = (jnp.asarray(rng.normal(size=(k, 4)), jnp.float32) for k in (3, 2))
    ia, ib = np.array([5, 1, 2]), np.array([0, 6])
    got = jax.jit(lambda a, b: place(7, (ia, a), (ib, b)))(a, b)  # row 3 and 4 named by neither
    want = jnp.zeros((7, 4)).at[ia].set(a).at[ib].set(b)
    np.testing.assert_array_equal(got, want)
    assert np.all(np.asarray(got)[[3, 4]] == 0)
    full = place(5, (np.array([4, 0, 2]), a[:, 0]), (np.array([1, 3]), b[:, 0]))  # a partition: no zero row
    np.testing.assert_array_equal(full, jnp.zeros(5).at[np.array([4, 0, 2])].set(a[:, 0]).at[np.array([1, 3])].set(b[:, 0]))


def test_many_runs_are_scattered_and_runs_may_cross_parts():
    rng = np.random.default_rng(2)
    base = jnp.asarray(rng.normal(size=(64, 3)), jnp.float32)
    index = rng.permutation(64)[:40]  # scattered rows: more runs than MAX_RUNS, the scatter
    values = jnp.asarray(rng.normal(size=(40, 3)), jnp.float32)
    np.testing.assert_array_equal(jax.jit(lambda b, v: set_rows(b, index, v))(base, values),
                                  base.at[index].set(values))
    program = str(jax.make_jaxpr(lambda b, v: set_rows(b, index, v))(base, values))
    assert "scatter" in program and "gather" not in program
    parts = (index[:20], values[:20]), (index[20:], values[20:])
    np.testing.assert_array_equal(place(64, *parts), jnp.zeros((64, 3)).at[index[:20]].set(values[:20])
                                  .at[index[20:]].set(values[20:]))
    a, b = jnp.arange(2.0), jnp.arange(3.0) + 10  # rows 0..4 read parts a then b: one run
    np.testing.assert_array_equal(place(5, (np.arange(2), a), (np.arange(2, 5), b)), jnp.concatenate([a, b]))


def test_bad_indices_are_refused():
    x = jnp.zeros((4, 2))
    with pytest.raises(ValueError, match="distinct"):
        set_rows(x, [1, 1], jnp.ones((2, 2)))
    with pytest.raises(ValueError, match="lie in"):
        set_rows(x, [4], jnp.ones((1, 2)))
    with pytest.raises(ValueError, match="same row"):
        place(4, ([0, 1], jnp.ones((2, 2))), ([1], jnp.ones((1, 2))))
    with pytest.raises(ValueError, match="2 indices for 3 rows"):
        place(4, ([0, 1], jnp.ones((3, 2))))
    with pytest.raises(ValueError, match="static"):
        jax.jit(lambda i: set_rows(x, i, jnp.ones((1, 2))))(jnp.array([0]))
