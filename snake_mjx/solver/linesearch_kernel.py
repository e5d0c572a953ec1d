"""The exact line search's step as one fused kernel (Pallas): the minimum of the Newton solve's
cost along its search direction, found and checked in a single program per batch member
(`exact_step`; SimConfig.line_search "exact_fused").

Why: `linesearch.exact_linesearch` is loop-free but still many small kernels on the GPU: the
rows' breakpoints, a sort of them, two cumulative sums, and three evaluations of the cost (each
a few reductions over the rows), around 80 kernels and 4 sorts a soft step (docs/performance.md,
the trace). Here they are one program that holds the member's rows as one tile.

The same minimum, found another way: f'(a) (module doc of `linesearch`) is continuous and
nondecreasing, so its zero is the smallest float a with f'(a) >= 0, and a bisection over the
bit patterns of the non-negative floats (ordered as integers) finds that float exactly in 31
halvings (63 in float64), each one evaluation of f' summed over the rows: no sort. Then, as in
`exact_linesearch`, one Newton step on the piece the minimiser lies in, and the step is kept
only where it lowers the cost (MJX's `_LSPoint.create` for the cost and its derivatives, row by
row). The cost's pieces are MJX's: contacts and limits quadratic while x = Jaref + a jv < 0,
friction-loss (Huber) rows linear beyond |x| >= f / D, equalities always quadratic.

Under `jax.vmap` `pallas_call` maps the batch onto the kernel's grid. Off the GPU the kernel runs
in Pallas's interpreter (the same arithmetic as XLA ops), which is what the CPU tests check
against `exact_linesearch` (tests/test_linesearch.py, tests/test_newton.py).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from jax.experimental import pallas as pl
from jax.experimental.pallas import triton as pltriton

from snake_mjx.solver.cholesky_kernel import padded_size

NUM_WARPS = 8  # 2,048 rows: 8 of each row quantity a thread at 256 threads


def _kernel(ne: int, nf: int, huber: bool, bits: jnp.dtype, halvings: int):
    """The kernel on rows padded to P (their D 0, so they add nothing): refs jaref, jv, efc_D,
    frictionloss (P,), gauss (16,) holding the Gauss term's (constant, linear, quadratic)
    coefficients in a in its first three lanes; out step (16,), the step in every lane."""

    def kernel(jaref_ref, jv_ref, d_ref, f_ref, gauss_ref, out_ref):
        jaref, jv, efc_D, f = jaref_ref[...], jv_ref[...], d_ref[...], f_ref[...]
        dtype = jaref.dtype
        lane = jax.lax.broadcasted_iota(jnp.int32, gauss_ref.shape, 0)
        g = gauss_ref[...]
        g0, g1, g2 = (jnp.sum(jnp.where(lane == i, g, 0.0)) for i in range(3))
        row = jax.lax.broadcasted_iota(jnp.int32, jaref.shape, 0)
        always = row < ne + nf  # equalities and friction rows: quadratic unless Huber-linear
        # the rows' quadratic terms (MJX's `quad`) and, on friction-loss rows, the linear ones
        q0, q1, q2 = 0.5 * efc_D * jaref * jaref, efc_D * jv * jaref, 0.5 * efc_D * jv * jv
        if huber:
            rf = (1.0 / (efc_D + (efc_D == 0.0) * mujoco.mjMINVAL)) * f
            lossy = (row >= ne) & always & (f > 0)
        zero = jnp.zeros((), dtype)

        def terms(a):
            """Each row's (constant, linear, quadratic) coefficients in a of its cost on the piece
            it is on at a."""
            x = jaref + a * jv
            on = always | (x < 0)
            t0, t1, t2 = (jnp.where(on, q, zero) for q in (q0, q1, q2))
            if huber:
                neg, pos = lossy & (x <= -rf), lossy & (x >= rf)
                t0 = jnp.where(neg, f * (-0.5 * rf - jaref), jnp.where(pos, f * (-0.5 * rf + jaref), t0))
                t1 = jnp.where(neg, -f * jv, jnp.where(pos, f * jv, t1))
                t2 = jnp.where(neg | pos, zero, t2)
            return t0, t1, t2

        def point(a):
            """(cost, f', f'') at a, as MJX's `_LSPoint.create` (pyramidal cones)."""
            t0, t1, t2 = terms(a)
            c0, c1, c2 = g0 + jnp.sum(t0), g1 + jnp.sum(t1), g2 + jnp.sum(t2)
            cost = a * a * c2 + a * c1 + c0
            return cost, 2 * a * c2 + c1, 2 * c2 + (c2 == 0) * mujoco.mjMINVAL

        def slope(a):
            _, t1, t2 = terms(a)
            return g1 + 2 * a * g2 + jnp.sum(t1 + 2 * a * t2)

        def halve(_, bounds):  # slope < 0 at lo (or lo = 0), slope >= 0 at hi (or hi = inf)
            lo, hi = bounds
            mid = lo + (hi - lo) // 2
            up = slope(jax.lax.bitcast_convert_type(mid, dtype)) >= 0
            return jnp.where(up, lo, mid), jnp.where(up, mid, hi)

        inf_bits = jnp.asarray(int(np.array(np.inf, dtype).view(bits)), bits)  # +inf's bit pattern
        _, hi = jax.lax.fori_loop(0, halvings, halve, (jnp.zeros((), bits), inf_bits))
        a_root = jax.lax.bitcast_convert_type(hi, dtype)  # the smallest float with f' >= 0 (0: f'(0) >= 0)
        cost_root, d0, d1 = point(a_root)
        a_newton = jnp.maximum(a_root - d0 / d1, 0.0)  # one Newton step on the root's piece
        cost_newton, _, _ = point(a_newton)
        cost_zero, _, _ = point(zero)
        alpha = jnp.where(cost_newton < cost_root, a_newton, a_root)
        improved = jnp.minimum(cost_root, cost_newton) < cost_zero
        out_ref[...] = jnp.full(out_ref.shape, improved * alpha, dtype)

    return kernel


def exact_step(jaref: jax.Array, jv: jax.Array, efc_D: jax.Array, frictionloss: jax.Array,
               quad_gauss: jax.Array, ne: int, nf: int, huber: bool,
               interpret: bool | None = None) -> jax.Array:
    """The exact line search's step along one search direction (vmap for a batch): the minimiser
    of the cost f(a) (module doc), or 0 where moving does not lower the cost.

    Rows in MJX's order, (nefc,) each: jaref (J qacc - aref), jv (J p), efc_D, frictionloss; rows
    [0, ne) equalities, [ne, ne + nf) friction (Huber rows where `huber` and frictionloss > 0),
    the rest contacts and limits. quad_gauss (3,): the Gauss term's (constant, linear, quadratic)
    coefficients in a along p, as MJX's line search forms them. Returns a () array in the rows'
    floating type (float32 at least); the same step as `linesearch.exact_linesearch` to round-off
    (another summation order). `interpret` defaults to True off the GPU (Pallas's interpreter)."""
    n = jaref.shape[-1]
    if any(x.shape != (n,) for x in (jaref, jv, efc_D, frictionloss)) or quad_gauss.shape != (3,):
        raise ValueError(f"exact_step takes four (nefc,) rows and a (3,) Gauss term, got "
                         f"{[x.shape for x in (jaref, jv, efc_D, frictionloss, quad_gauss)]}")
    if not 0 <= ne <= ne + nf <= n:
        raise ValueError(f"ne {ne} and nf {nf} do not fit {n} rows")
    if interpret is None:
        interpret = jax.default_backend() != "gpu"
    dtype = jnp.promote_types(jnp.result_type(jaref, jv, efc_D, frictionloss, quad_gauss), jnp.float32)
    bits, halvings = (jnp.int64, 63) if dtype == jnp.float64 else (jnp.int32, 31)
    p = padded_size(n)
    rows = [jnp.pad(x.astype(dtype), (0, p - n)) for x in (jaref, jv, efc_D, frictionloss)]
    gauss = jnp.pad(quad_gauss.astype(dtype), (0, 13))
    step = pl.pallas_call(_kernel(ne, nf, huber, bits, halvings),
                          out_shape=jax.ShapeDtypeStruct((16,), dtype),
                          compiler_params=pltriton.CompilerParams(num_warps=NUM_WARPS, num_stages=1),
                          interpret=interpret)(*rows, gauss)
    return step[0]
