"""A small SPD solve, x = S^-1 y, as one fused kernel (Pallas): the Cholesky factorisation and
both triangular solves of the arrow Newton direction's Schur complement (20 x 20) in a single
program per batch member (`spd_solve`); and the same with the complement formed in that
program from its parts (`complement_solve`).

Why: `jax.scipy.linalg.cho_factor` / `cho_solve` run as separate library calls on the GPU (a
batched Cholesky and two batched triangular solves, with the copies and checks around them),
once per Newton iteration, and the direction is the costliest part of the soft step's solver on
the GPU (docs/design.md, "The fused Schur solve"). Here the matrix is padded to a power of
two (Triton's tiles), held in one program's registers, and factorised right-looking, column by
column, with the forward substitution folded into the same loop (each column of L is used as
soon as it is known) and the back substitution after it. The loops are unrolled in Python over
the matrix's true size, so the padding costs lanes, never steps. Indices are static: a column is
read as a masked sum, which is what a register tile allows.

Under `jax.vmap` `pallas_call` maps the batch onto the kernel's grid. Off the GPU the kernel runs
in Pallas's interpreter (the same arithmetic as XLA ops), which is what the CPU tests check
against `cho_solve` (tests/test_newton.py); the choice between this and `cho_solve` is
`SimConfig.schur_solve`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.experimental import pallas as pl
from jax.experimental.pallas import triton as pltriton


NUM_WARPS = 2  # one 64 x 64 float32 tile: 64 registers a thread at 64 threads


def _padded_size(n: int) -> int:
    """The power of two (at least 16) that holds n: Triton's tile shapes are powers of two."""
    return max(16, 1 << (n - 1).bit_length())


def _factor_solve(a: jax.Array, y: jax.Array, n: int) -> jax.Array:
    """S^-1 y inside a kernel, for the (p, p) register tile `a` holding S in its leading (n, n)
    and the (p,) tile `y`. One tile holds the matrix and, column by column, L in its place
    (column k of L replaces column k of the trailing matrix once it is known), so a program
    keeps one p x p tile in registers."""
    p = a.shape[0]
    row = jax.lax.broadcasted_iota(jnp.int32, (p,), 0)
    row2d = jax.lax.broadcasted_iota(jnp.int32, (p, p), 0)
    col2d = jax.lax.broadcasted_iota(jnp.int32, (p, p), 1)
    for k in range(n):  # right-looking Cholesky, L z = y alongside
        column = jnp.sum(jnp.where(col2d == k, a, 0.0), axis=1)  # the trailing matrix's column k
        pivot = jnp.sqrt(jnp.sum(jnp.where(row == k, column, 0.0)))
        lk = jnp.where(row >= k, column / pivot, 0.0)  # column k of L (L_kk = pivot)
        trailing = (row2d > k) & (col2d > k)
        a = jnp.where(col2d == k, lk[:, None], jnp.where(trailing, a - lk[:, None] * lk[None, :], a))
        zk = jnp.sum(jnp.where(row == k, y, 0.0)) / pivot
        y = jnp.where(row == k, zk, jnp.where(row > k, y - lk * zk, y))
    x = y  # L^T x = z, last row first: x_k = (z_k - sum_{i > k} L_ik x_i) / L_kk
    for k in reversed(range(n)):
        lk = jnp.sum(jnp.where(col2d == k, a, 0.0), axis=1)
        below = jnp.sum(jnp.where(row > k, lk * x, 0.0))
        xk = (jnp.sum(jnp.where(row == k, x, 0.0)) - below) / jnp.sum(jnp.where(row == k, lk, 0.0))
        x = jnp.where(row == k, xk, x)
    return x


def _kernel(n: int):
    """The kernel for an n x n system padded to (p, p): refs s (p, p), y (p,), out x (p,)."""

    def kernel(s_ref, y_ref, x_ref):
        x_ref[...] = _factor_solve(s_ref[...], y_ref[...], n)

    return kernel


def spd_solve(s: jax.Array, y: jax.Array, interpret: bool | None = None) -> jax.Array:
    """S^-1 y for one symmetric positive definite (n, n) S and (n,) y (vmap for a batch).

    Reads S's lower triangle and diagonal as the Cholesky does (the update keeps the trailing
    matrix symmetric, so S's strict upper triangle must equal its lower one: symmetrise first).
    A matrix that is not positive definite gives NaNs, as `cho_factor` does. `interpret`
    defaults to True off the GPU (Pallas's interpreter)."""
    n = s.shape[-1]
    if s.shape != (n, n) or y.shape != (n,):
        raise ValueError(f"spd_solve takes one (n, n) matrix and (n,) vector, got {s.shape}, {y.shape}")
    if interpret is None:
        interpret = jax.default_backend() != "gpu"
    p = _padded_size(n)
    s_pad = jnp.zeros((p, p), s.dtype).at[:n, :n].set(s)
    y_pad = jnp.zeros((p,), y.dtype).at[:n].set(y)
    x = pl.pallas_call(_kernel(n), out_shape=jax.ShapeDtypeStruct((p,), y.dtype),
                       compiler_params=pltriton.CompilerParams(num_warps=NUM_WARPS, num_stages=1),
                       interpret=interpret)(s_pad, y_pad)
    return x[:n]


# columns of J (rows of the constraint) and of the groups taken a step: Triton's tiles are powers
# of two, and (32, 128) float32 tiles of J and of J times the weights fit one program's registers
CHUNK = 128
COMPLEMENT_NUM_WARPS = 4


def _complement_kernel(n: int, j_chunks: int, u_chunks: int):
    """The kernel for `complement_solve` on inputs padded to p rows and to whole chunks: refs a0
    (p, p), jac (p, j_chunks * CHUNK), weight (j_chunks * CHUNK,), coupling (p, u_chunks *
    CHUNK), inv_c (u_chunks * CHUNK,), y (p,); out x (p,)."""
    contract_columns = (((1,), (1,)), ((), ()))  # x @ y.T

    def product(x, y):  # full precision (Triton's IEEE dot, not TF32)
        return jax.lax.dot_general(x, y, contract_columns, precision=jax.lax.Precision.HIGHEST,
                                   preferred_element_type=x.dtype)

    def add_weighted_gram(s, x_ref, w_ref, chunks, sign):  # s + sign * X diag(w) X^T, a chunk at a time
        for i in range(chunks):
            cols = pl.ds(i * CHUNK, CHUNK)
            x = x_ref[:, cols]
            s = s + sign * product(x * w_ref[cols][None, :], x)
        return s

    def kernel(a0_ref, jac_ref, weight_ref, coupling_ref, inv_c_ref, y_ref, x_ref):
        s = add_weighted_gram(a0_ref[...], jac_ref, weight_ref, j_chunks, 1.0)  # + J_r^T diag(D active) J_r
        s = add_weighted_gram(s, coupling_ref, inv_c_ref, u_chunks, -1.0)  # - U diag(1/c) U^T
        x_ref[...] = _factor_solve(0.5 * (s + s.T), y_ref[...], n)  # symmetrised, as MJX

    return kernel


def complement_solve(a0: jax.Array, jac_t: jax.Array, weight: jax.Array, coupling: jax.Array,
                     inv_c: jax.Array, y: jax.Array, interpret: bool | None = None) -> jax.Array:
    """S^-1 y for S = a0 + jac_t diag(weight) jac_t^T - coupling diag(inv_c) coupling^T, formed,
    symmetrised, factorised and solved in one kernel (vmap for a batch; SimConfig.schur_solve
    "fused_complement").

    Why: this is the arrow Newton direction's Schur complement (newton.arrow_hessian_solve: a0
    the robot's part of M, jac_t the robot's columns of J dof-major, weight D * active, coupling
    and inv_c the row groups' columns and 1 / c at their blocks). Formed by XLA, its two (n, n)
    products go to cuBLAS as batched GEMMs, 8 kernels a soft step taking 0.36 ms at batch 256 on
    an H100 (docs/performance.md), before `spd_solve`'s kernel; here the products stream through
    one program per batch member in (p, CHUNK) tiles and the factorisation follows in the same
    program. Shapes: a0 (n, n), jac_t (n, K), weight (K,), coupling (n, G), inv_c (G,), y (n,).
    The same arithmetic as forming S and calling `spd_solve`, another summation order: float32
    round-off. Computes in the inputs' floating type (float32 at least). `interpret` defaults to
    True off the GPU (Pallas's interpreter)."""
    n = a0.shape[-1]
    k, g = jac_t.shape[-1], coupling.shape[-1]
    if (a0.shape != (n, n) or jac_t.shape != (n, k) or weight.shape != (k,) or coupling.shape != (n, g)
            or inv_c.shape != (g,) or y.shape != (n,)):
        raise ValueError(f"complement_solve takes a0 (n, n), jac_t (n, K), weight (K,), coupling (n, G), "
                         f"inv_c (G,), y (n,); got {a0.shape}, {jac_t.shape}, {weight.shape}, "
                         f"{coupling.shape}, {inv_c.shape}, {y.shape}")
    if interpret is None:
        interpret = jax.default_backend() != "gpu"
    p = _padded_size(n)
    j_chunks, u_chunks = max(1, -(-k // CHUNK)), max(1, -(-g // CHUNK))
    dtype = jnp.promote_types(jnp.result_type(a0, jac_t, weight, coupling, inv_c, y), jnp.float32)

    def pad(x, rows, cols):
        x = x.astype(dtype)
        return jnp.pad(x, [(0, rows - x.shape[0])] + ([(0, cols - x.shape[1])] if x.ndim == 2 else []))

    args = (pad(a0, p, p), pad(jac_t, p, j_chunks * CHUNK), pad(weight, j_chunks * CHUNK, None),
            pad(coupling, p, u_chunks * CHUNK), pad(inv_c, u_chunks * CHUNK, None), pad(y, p, None))
    x = pl.pallas_call(_complement_kernel(n, j_chunks, u_chunks), out_shape=jax.ShapeDtypeStruct((p,), dtype),
                       compiler_params=pltriton.CompilerParams(num_warps=COMPLEMENT_NUM_WARPS, num_stages=1),
                       interpret=interpret)(*args)
    return x[:n].astype(y.dtype)
