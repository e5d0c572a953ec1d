"""Rows written at static indices as slices of the parts, where `x.at[index].set(values)` is a
scatter.

Why: the step writes many arrays row by row at indices that the model fixes: the tree passes'
results at the tree's and the leaves' bodies (`treepass`), the block slots' qpos and qvel and
their bodies' body_pos (`physics.floor.Pool`), and the servo references' qvel. Traced as
`.at[].set`, each is a scatter; on the GPU XLA runs a scatter as a kernel of its own after a
copy (or a fill) of the array it writes into. With the indices known while tracing, every output
row's source is known too, and on the package's models the sources run in a few contiguous
blocks (the robot's dofs are the last 20 of 574, the servo references the 14 before them): the
same array is a concatenation of a few slices of the parts (and of zeros), which XLA fuses into
the kernel that produces or consumes it, the batch axis left where it is. A permutation of many
short runs stays the scatter: as one gather with constant indices, under `vmap` on the GPU it
reads the batch as its minor axis (an (nv, batch) layout), which in one H100 trace of the soft
step at batch 256 made J^T f's assembly in the Newton solve's constraint update 0.273 ms a step
(3 calls), where an earlier trace of the scattering code had 0.073 ms for the whole stage
(docs/bench/h100_2026-12-22_soft_trace_b256_static_gather.json and
h100_2026-12-22_soft_trace_b256_dofmajor.json). Pure data
movement either way: the results equal the scatters' bit for bit (tests/test_static_rows.py).
Which form is faster is measured per call site, not assumed (docs/performance.md's A/B table):
the Newton solve's robot-and-block vectors (`arrow.ArrowLayout.assemble`) are scatters again,
since as slices they made the soft step slower.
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
    named, offset = [], 0
    for index, values in parts:
        index = _static_index(index, n, "place")
        if np.any(source[index] >= 0):
            raise ValueError("place: two parts name the same row")
        values = jnp.asarray(values)
        if values.shape[0] != index.size:
            raise ValueError(f"place: {index.size} indices for {values.shape[0]} rows of values")
        source[index] = offset + np.arange(index.size)
        named.append((index, values))
        offset += index.size

    def scatter():
        out = jnp.zeros((n,) + named[0][1].shape[1:], jnp.result_type(*(v for _, v in named)))
        for index, values in named:
            out = out.at[index].set(values)
        return out

    return _from_sources([v for _, v in named], source, scatter)


def set_rows(base: jax.Array, index, values: jax.Array) -> jax.Array:
    """`base.at[index].set(values)` for a static index of distinct rows, from `base` and
    `values` laid end to end (`_from_sources`). `values` has len(index) rows of base's trailing
    shape (or as many elements, reshaped)."""
    n = base.shape[0]
    index = _static_index(index, n, "set_rows")
    values = jnp.asarray(values, base.dtype).reshape((index.size,) + base.shape[1:])
    source = np.arange(n)
    source[index] = n + np.arange(index.size)
    return _from_sources([base, values], source, lambda: base.at[index].set(values))


# more contiguous runs than this and the rows are scattered (module doc)
MAX_RUNS = 16


def _runs(source: np.ndarray) -> list[tuple[int, int]]:
    """`source` (row -> row of the parts laid end to end, -1 for a zero row) as maximal runs
    (first source row or -1, length), each a slice of one array or a block of zeros."""
    runs = []
    for i, src in enumerate(source):
        if runs:
            first, length = runs[-1]
            if (src < 0 and first < 0) or (src >= 0 and first >= 0 and src == first + length):
                runs[-1] = (first, length + 1)
                continue
        runs.append((int(src) if src >= 0 else -1, 1))
    return runs


def _from_sources(parts: list[jax.Array], source: np.ndarray, scatter) -> jax.Array:
    """The rows `source` names (-1: zeros) from `parts` laid end to end: a concatenation of
    slices where they run in at most MAX_RUNS blocks, else `scatter()` (the caller's
    `.at[].set`, not a gather: module doc)."""
    runs = _runs(source)
    if len(runs) > MAX_RUNS:
        return scatter()
    dtype = jnp.result_type(*parts)
    trailing = parts[0].shape[1:]
    starts = np.cumsum([0] + [p.shape[0] for p in parts])
    pieces = []
    for first, length in runs:
        if first < 0:
            pieces.append(jnp.zeros((length,) + trailing, dtype))
            continue
        k = int(np.searchsorted(starts, first, side="right") - 1)  # the part the run starts in
        while length:  # a run may cross from one part into the next
            take = min(length, int(starts[k + 1]) - first)
            pieces.append(parts[k][first - starts[k]: first - starts[k] + take].astype(dtype))
            first, length, k = first + take, length - take, k + 1
    return pieces[0] if len(pieces) == 1 else jnp.concatenate(pieces, axis=0)
