"""Rows written at static indices as one gather, where `x.at[index].set(values)` is a scatter.

Why: the step writes many arrays row by row at indices that the model fixes: a vector put
together from its robot and block parts (`arrow.ArrowLayout.assemble`, several times a Newton
solve), the tree passes' results at the tree's and the leaves' bodies (`treepass`), the block
slots' qpos and qvel and the servo references' qvel. Traced as `.at[].set`, each is a scatter;
on the GPU XLA runs a scatter as a kernel of its own after a copy (or a fill) of the array it
writes into, so a vector assembled from two parts costs a fill and two scatter kernels. With the
indices known while tracing, every output row's source is known too: the same array is one gather
with constant indices from the parts laid end to end, which XLA fuses into the kernel that
produces or consumes it. Pure data movement: the results equal the scatters' bit for bit
(tests/test_static_rows.py).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np


def _static_index(index, n: int, what: str) -> np.ndarray:
    """`index` as a flat int64 numpy array of distinct rows in [0, n); a ValueError otherwise
    (a traced index cannot be read while tracing: it needs the scatter)."""
    try:
        index = np.asarray(index, np.int64).ravel()
    except jax.errors.TracerArrayConversionError:
        raise ValueError(f"{what}: the index must be static (numpy), not a traced array") from None
    if index.size and (index.min() < 0 or index.max() >= n):
        raise ValueError(f"{what}: indices must lie in [0, {n}), got {index.min()}..{index.max()}")
    if np.unique(index).size != index.size:
        raise ValueError(f"{what}: indices must be distinct")
    return index


def place(n: int, *parts: tuple) -> jax.Array:
    """The (n, ...) array whose rows `index` are `values`, for each (index, values) of `parts`,
    and zero in rows that no part names: `zeros(n).at[i1].set(v1).at[i2].set(v2)...` for
    static, disjoint indices. Every `values` has len(index) rows of one trailing shape."""
    if not parts:
        raise ValueError("place needs at least one (index, values) part")
    source = np.full(n, -1, np.int64)
    rows, offset = [], 0
    for index, values in parts:
        index = _static_index(index, n, "place")
        if np.any(source[index] >= 0):
            raise ValueError("place: two parts name the same row")
        values = jnp.asarray(values)
        if values.shape[0] != index.size:
            raise ValueError(f"place: {index.size} indices for {values.shape[0]} rows of values")
        source[index] = offset + np.arange(index.size)
        rows.append(values)
        offset += index.size
    if np.any(source < 0):  # rows no part names: one zero row to read them from
        rows.append(jnp.zeros((1,) + rows[0].shape[1:], jnp.result_type(*rows)))
        source[source < 0] = offset
    return jnp.concatenate(rows, axis=0)[source]


def set_rows(base: jax.Array, index, values: jax.Array) -> jax.Array:
    """`base.at[index].set(values)` for a static index of distinct rows, as one gather from
    `base` and `values` laid end to end. `values` has len(index) rows of base's trailing shape
    (or as many elements, reshaped)."""
    n = base.shape[0]
    index = _static_index(index, n, "set_rows")
    values = jnp.asarray(values, base.dtype).reshape((index.size,) + base.shape[1:])
    source = np.arange(n)
    source[index] = n + np.arange(index.size)
    return jnp.concatenate([base, values], axis=0)[source]
