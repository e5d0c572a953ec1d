"""A small SPD solve, x = S^-1 y, as one fused kernel (Pallas): the Cholesky factorisation and
both triangular solves of the arrow Newton direction's Schur complement (20 x 20) in a single
program per batch member.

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


def padded_size(n: int) -> int:
    """The power of two (at least 16) that holds n: Triton's tile shapes are powers of two."""
    return max(16, 1 << (n - 1).bit_length())


def _kernel(n: int):
    """The kernel for an n x n system padded to (p, p): refs s (p, p), y (p,), out x (p,). One
    tile holds the matrix and, column by column, L in its place (column k of L replaces column k
    of the trailing matrix once it is known), so a program keeps one p x p tile in registers."""

    def kernel(s_ref, y_ref, x_ref):
        a = s_ref[...]
        y = y_ref[...]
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
        x_ref[...] = x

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
    p = padded_size(n)
    s_pad = jnp.zeros((p, p), s.dtype).at[:n, :n].set(s)
    y_pad = jnp.zeros((p,), y.dtype).at[:n].set(y)
    x = pl.pallas_call(_kernel(n), out_shape=jax.ShapeDtypeStruct((p,), y.dtype),
                       compiler_params=pltriton.CompilerParams(num_warps=NUM_WARPS, num_stages=1),
                       interpret=interpret)(s_pad, y_pad)
    return x[:n]
