"""The exact line search of the Newton solve with pyramidal cones: a sort over breakpoints in
place of MJX's iterative zoom.

Why: along a search direction p the solver's cost f(a) = gauss(qacc + a p) + sum_j s_j(Jaref_j
+ a jv_j) is a convex piecewise quadratic in a (jv = J p): a contact or limit row is quadratic
where x = Jaref + a jv < 0 and zero elsewhere; a friction-loss row (the servo's bounded torque,
`config.RobotConfig.max_torque`) is quadratic for |x| < r f and linear outside; an equality row
is always quadratic. So f'(a) is continuous, piecewise linear and nondecreasing, and its zero is
found exactly from the a > 0 where rows change piece (breakpoints): sort them, add up each
row's change of derivative coefficients in order (a cumulative sum), and take the first
breakpoint at which f' >= 0; f' is linear before it, so its zero is closed-form there.

MJX 3.17.0's `_linesearch` instead runs up to `ls_iterations` (6) zoom steps, each of three
evaluations of f and its derivatives over every row plus the bracket's bookkeeping, inside a
`lax.scan` of `lax.cond`: on the CPU most of the Newton solve's thunks (docs/design.md, "The
exact line search"), and on the GPU each is its own small kernel. Here
a line search is a fixed, loop-free handful: the products J p and M p, one sort of the rows'
breakpoints, two cumulative sums, and three evaluations of f (at 0, at the closed-form minimiser
and after one Newton correction of it, which takes out the cumulative sums' float round-off).

The step it returns minimises f along p (to round-off), where MJX's zoom stops once |f'| <
tolerance * ls_tolerance * |p| * trace(M) or its iterations run out: the two give the same Newton
iterates to the zoom's tolerance (tests/test_linesearch.py; the 2 s check against plain MuJoCo
in experiments/lever_fidelity.py). It reaches into MJX's private solver module (`_LSPoint`, the
`Context`) like snake_mjx.solver.newton, hence the pinned mujoco-mjx.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from mujoco import mjx
from mujoco.mjx._src import solver as mjx_solver
from mujoco.mjx._src import support
from mujoco.mjx._src.types import ConeType, DisableBit

from snake_mjx.solver.linesearch_kernel import exact_step


def _has_frictionloss(m: mjx.Model) -> bool:
    """Whether the friction rows are friction-loss (Huber) rows, as MJX's `_LSPoint` decides."""
    return bool((m._impl.dof_hasfrictionloss.any() or m._impl.tendon_hasfrictionloss.any())
                and not m.opt.disableflags & DisableBit.FRICTIONLOSS)


def breakpoints(jaref: jax.Array, jv: jax.Array, efc_D: jax.Array, frictionloss: jax.Array,
                ne: int, nf: int, huber: bool):
    """Where along a > 0 each constraint row changes piece, and its pieces' derivative terms.

    A row's cost on a piece is q0 + q1 a + q2 a^2; the derivative terms are (q1, q2). Returns
    (slope0, curve0): the rows' summed (q1, q2) just after a = 0; and (at, d1, d2): each
    breakpoint's a (+inf where there is none) and the change of (q1, q2) it brings. Rows
    [0, ne) are equalities, [ne, ne + nf) friction (Huber if `huber` and frictionloss > 0), the
    rest contacts and limits (MJX's row order)."""
    x, sign = jaref, jnp.sign(jv)
    q1, q2 = efc_D * jv * jaref, 0.5 * efc_D * jv * jv
    # contacts and limits: quadratic while x < 0 (just after a = 0: x < 0, or x = 0 going down)
    side = slice(ne + nf, None)
    on0 = (x[side] < 0) | ((x[side] == 0) & (jv[side] < 0))
    slope0 = jnp.sum(jnp.where(on0, q1[side], 0.0))
    curve0 = jnp.sum(jnp.where(on0, q2[side], 0.0))
    cross = -x[side] / jnp.where(jv[side] == 0, 1.0, jv[side])
    at = [jnp.where((jv[side] != 0) & (cross > 0), cross, jnp.inf)]
    d1, d2 = [-sign[side] * q1[side]], [-sign[side] * q2[side]]
    # equalities: always quadratic
    slope0 += jnp.sum(q1[:ne])
    curve0 += jnp.sum(q2[:ne])
    fr = slice(ne, ne + nf)
    if not huber:  # friction rows without loss: always quadratic
        slope0 += jnp.sum(q1[fr])
        curve0 += jnp.sum(q2[fr])
        return slope0, curve0, jnp.concatenate(at), jnp.concatenate(d1), jnp.concatenate(d2)
    # friction loss f: linear (slope -f or +f in x) for x <= -r f and x >= r f, r = 1 / D
    f, xf, jvf, sf = frictionloss[fr], x[fr], jv[fr], sign[fr]
    rf = f / (efc_D[fr] + (efc_D[fr] == 0.0) * 1e-15)
    lin = f > 0
    below = lin & ((xf < -rf) | ((xf == -rf) & (jvf <= 0)))
    above = lin & ((xf > rf) | ((xf == rf) & (jvf >= 0)))
    slope0 += jnp.sum(jnp.where(below, -f * jvf, jnp.where(above, f * jvf, q1[fr])))
    curve0 += jnp.sum(jnp.where(below | above, 0.0, q2[fr]))
    safe_jv = jnp.where(jvf == 0, 1.0, jvf)
    # crossing x = -r f upward enters the quadratic piece (+1), crossing x = +r f upward leaves it
    for edge, lin_q1, upward in ((-rf, -f * jvf, 1.0), (rf, f * jvf, -1.0)):
        cross = (edge - xf) / safe_jv
        at.append(jnp.where(lin & (jvf != 0) & (cross > 0), cross, jnp.inf))
        d1.append(upward * sf * (q1[fr] - lin_q1))
        d2.append(upward * sf * q2[fr])
    return slope0, curve0, jnp.concatenate(at), jnp.concatenate(d1), jnp.concatenate(d2)


def minimiser(slope0, curve0, at, d1, d2):
    """The a >= 0 where f'(a) = slope(a) + 2 curve(a) a crosses zero, from `breakpoints`: sort
    the breakpoints, accumulate their changes, take the first breakpoint where f' >= 0, and solve
    the linear f' of the piece before it (0 if f'(0) >= 0: p is no descent direction)."""
    at, d1, d2 = jax.lax.sort((at, d1, d2), num_keys=1)
    slope = slope0 + jnp.cumsum(d1) - d1  # on the piece that ends at each breakpoint
    curve = curve0 + jnp.cumsum(d2) - d2
    deriv = jnp.where(jnp.isfinite(at), slope + 2.0 * curve * at, jnp.inf)
    # past the last breakpoint f' is slope_end + 2 curve_end a (curve_end > 0: the Gauss term)
    at = jnp.append(at, jnp.inf)
    slope = jnp.append(slope, slope0 + jnp.sum(d1))
    curve = jnp.append(curve, curve0 + jnp.sum(d2))
    deriv = jnp.append(deriv, jnp.inf)
    k = jnp.argmax(deriv >= 0)
    start = jnp.where(k > 0, at[jnp.maximum(k - 1, 0)], 0.0)
    a = -slope[k] / (2.0 * jnp.maximum(curve[k], jnp.finfo(curve.dtype).tiny))
    return jnp.clip(a, start, at[k])


def exact_linesearch(m: mjx.Model, d: mjx.Data, ctx: mjx_solver.Context,
                     fused: bool = False) -> mjx_solver.Context:
    """MJX's `_linesearch` contract (move qacc, Ma and Jaref along ctx.search to the line's
    minimum, where it lowers the cost) with the exact minimiser of the module doc, pyramidal
    cones only. `fused` (SimConfig.line_search "exact_fused"): the minimiser, its Newton step
    and the cost check in one kernel (`linesearch_kernel.exact_step`), the same step to round-off."""
    if m.opt.cone != ConeType.PYRAMIDAL:
        raise ValueError("exact_linesearch handles pyramidal cones only")
    impl = d._impl
    mv = support.mul_m(m, d, ctx.search)
    jv = impl.efc_J @ ctx.search
    quad_gauss = jnp.stack((ctx.gauss, jnp.dot(ctx.search, ctx.Ma) - jnp.dot(ctx.search, d.qfrc_smooth),
                            0.5 * jnp.dot(ctx.search, mv)))
    huber = _has_frictionloss(m)
    if fused:
        step = exact_step(ctx.Jaref, jv, impl.efc_D, impl.efc_frictionloss, quad_gauss,
                          impl.ne, impl.nf, huber)
    else:
        step = _sorted_step(m, d, ctx, jv, quad_gauss, huber)
    return ctx.replace(qacc=ctx.qacc + step * ctx.search, Ma=ctx.Ma + step * mv,
                       Jaref=ctx.Jaref + step * jv)


def _sorted_step(m: mjx.Model, d: mjx.Data, ctx: mjx_solver.Context, jv: jax.Array,
                 quad_gauss: jax.Array, huber: bool) -> jax.Array:
    """The step along ctx.search (jv = J p) from the sorted breakpoints (module doc), its Newton
    correction and the cost check: 0 where moving does not lower the cost."""
    impl = d._impl
    quad = (jnp.stack((0.5 * ctx.Jaref * ctx.Jaref, jv * ctx.Jaref, 0.5 * jv * jv)) * impl.efc_D).T
    zero = jnp.zeros(())

    def point(a):
        return mjx_solver._LSPoint.create(m, d, ctx, a, jv, quad, quad_gauss, zero, zero, zero, zero)

    slope0, curve0, at, d1, d2 = breakpoints(ctx.Jaref, jv, impl.efc_D, impl.efc_frictionloss,
                                             impl.ne, impl.nf, huber)
    a_sorted = minimiser(slope0 + quad_gauss[1], curve0 + quad_gauss[2], at, d1, d2)
    # one Newton step on the piece the minimiser lies in, with f's derivatives summed afresh
    # over the rows: it takes out the cumulative sums' round-off
    first = point(a_sorted)
    a_newton = jnp.maximum(first.alpha - first.deriv_0 / first.deriv_1, 0.0)
    second = point(a_newton)
    p0 = point(jnp.zeros(()))
    alpha = jnp.where(second.cost < first.cost, a_newton, a_sorted)
    improved = jnp.minimum(first.cost, second.cost) < p0.cost
    return improved * alpha
