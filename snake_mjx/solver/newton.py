"""MJX's Newton constraint solver with the arrow-shaped Hessian (on both floors) solved by its
Schur complement instead of a dense Cholesky factorisation of all nv dofs.

Why: on the soft floor nv = 574 (the robot's 20 dofs, its 14 servo references, and one slide dof
per block slot), and MJX's Newton step forms H = M + J^T D J (nv x nv) and factorises it every
iteration, which with MJX's own solve is most of a soft CPU step (docs/design.md). But H has a
fixed sparsity that MJX cannot see: a block's slide dof hangs from the world, and so does each
servo reference's hinge, so M has no entries between them and the robot or each other; and every
constraint row (a link-block contact, a ground contact, a servo's row, a joint limit) touches at
most one of them (a contact its block, a servo's row its reference), so J^T D J has none either.
With the blocks and the references as the "block" dofs (`Simulator.arrow`; with the references
among them the dense part is the robot's own 20 dofs, not 34: docs/design.md, "The arrow split")
H is then

    H = [[A, B], [B^T, diag(c)]]   (robot dofs first, A: nr x nr, c: nb block diagonal)

and H x = g is solved exactly through the nr x nr Schur complement S = A - B diag(1/c) B^T:
x_r = S^-1 (g_r - B (g_b / c)), x_b = (g_b - B^T x_r) / c. The solver's iterates are the same
Newton iterates as MJX's (same line search, same constraint update, same stopping rule): only the
linear algebra of the search direction changes, so results differ from `mjx.step` by float
round-off alone (tests/test_newton.py checks the direction against MJX's dense solve and a step
against `mjx.step`). `SimConfig.line_search = "exact"` swaps MJX's zoom line search for
`snake_mjx.solver.linesearch`'s exact one (the same iterates to the zoom's tolerance), and
"exact_fused" for that search in one kernel (`snake_mjx.solver.linesearch_kernel`). The dofs' split
and the constraint Jacobian in it (never the dense efc_J: its robot columns and one block entry
per row) are `snake_mjx.solver.arrow`'s.

This reaches into MJX's private solver module (`mujoco.mjx._src.solver`: `Context`,
`_linesearch`, `_update_constraint`, and `_while_loop_scan`, swapped while an unrolled solve is
traced), which is why mujoco and mujoco-mjx are pinned (3.17.0); `step` mirrors `mjx.forward`
+ `mjx.euler` of that version, its smooth part from `snake_mjx.solver.smooth`.
"""

from __future__ import annotations

import contextlib
import functools

import jax
import jax.numpy as jnp
import mujoco
from mujoco import mjx
from mujoco.mjx._src import forward as mjx_forward
from mujoco.mjx._src import solver as mjx_solver
from mujoco.mjx._src.types import DisableBit

from snake_mjx.solver.arrow import ArrowJacobian, ArrowLayout, RowBlocks, mass_parts, row_groups, solve_mass
from snake_mjx.solver.cholesky_kernel import spd_solve
from snake_mjx.config import LINE_SEARCHES, SCHUR_SOLVES, SOLVER_LOOPS
from snake_mjx.solver.linesearch import exact_linesearch
from snake_mjx.solver.smooth import smooth_dynamics


def arrow_hessian_solve(m: mjx.Model, d: mjx.Data, active: jax.Array, grad: jax.Array,
                        arrow: ArrowLayout, rows: RowBlocks, schur_solve: str = "cholesky") -> jax.Array:
    """H^-1 grad for H = M + J^T diag(D * active) J, through the Schur complement (module doc).
    The block columns of J enter as one entry per row (`RowBlocks`): B and diag(c) are segment
    sums over the rows, O(nefc * nr), not the (nr x nefc) @ (nefc x nb) product of the dense
    block columns (nr * nefc * nb multiply-adds a call). A pyramidal contact's rows share one
    block, so they are summed first (`arrow.row_groups`: `rows` in `constraint_rows`' order) and
    the scatter into the blocks adds one term a contact instead of one a row (a quarter of the
    atomic adds at condim 3). Where no two groups can touch one block (`arrow.blocks_exclusive`:
    the package's floors) B is never formed: the Schur complement is a product over the groups'
    columns, and B's products with vectors are gathers and a scatter of one scalar a group
    (docs/design.md, "The complement in the row groups' space"). `schur_solve`
    (SimConfig.schur_solve): the Schur system by `cho_factor` / `cho_solve`, or by
    `cholesky_kernel.spd_solve`'s one fused kernel."""
    r, b = arrow.robot_dof, arrow.block_dof
    weight = d._impl.efc_D * active
    weighted_t = rows.jac_robot_t * weight  # (nr, nefc): D J's robot columns, dof-major
    m_rr, m_bb = mass_parts(m, d, arrow)
    a = m_rr + weighted_t @ rows.jac_robot_t.T  # (nr, nr)
    groups = row_groups(d, rows.value.shape[0])
    group_block = groups.first(rows.block)

    def block_sum(x):  # (ngroups,) -> (nb,): each group's term added into its block
        return jax.ops.segment_sum(x, group_block, b.size)

    # (nr, ngroups): each group's column of B, its rows summed (zero for a group that touches no
    # block: its rows' block entries are 0)
    coupling_groups = groups.sum(weighted_t * rows.value)
    c = m_bb + block_sum(groups.sum(weight * rows.value**2))  # (nb,) the block diagonal
    g_r, g_b = grad[r], grad[b]
    if arrow.blocks_exclusive:
        # B = U P (U: the groups' columns, P: (ngroups, nb) each group's block), and no two groups
        # that touch a block share one, so B diag(1/c) B^T = U diag(1/c[group_block]) U^T:
        # formed in the groups' space, with gathers, no (nr, nb) B and no scatter of its columns
        schur = a - (coupling_groups / c[group_block]) @ coupling_groups.T
        rhs = g_r - coupling_groups @ (g_b / c)[group_block]
    else:
        coupling = jax.vmap(block_sum)(coupling_groups)  # (nr, nb): B
        coupling_over_c = coupling / c
        schur = a - coupling_over_c @ coupling.T
        rhs = g_r - coupling_over_c @ g_b
    schur = 0.5 * (schur + schur.T)  # as MJX: symmetrise before Cholesky
    if schur_solve == "fused":
        x_r = spd_solve(schur, rhs)
    else:
        x_r = jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(schur), rhs)
    x_b = (g_b - block_sum(x_r @ coupling_groups)) / c  # B^T x_r = P^T (U^T x_r)
    return arrow.assemble(x_r, x_b)


# the solve's parts under their own `jax.named_scope` (bench --trace reports each): {scope: label}
_LINE_SEARCH, _CONSTRAINT_UPDATE, _DIRECTION = ("newton_line_search", "newton_constraint_update",
                                               "newton_direction")
SOLVER_PARTS = {_LINE_SEARCH: "line search", _CONSTRAINT_UPDATE: "constraint update",
                _DIRECTION: "direction (arrow solve)"}


def _scoped(scope: str, fn):
    """`fn` traced under `jax.named_scope(scope)` (its kernels carry the scope's name)."""
    def run(*args):
        with jax.named_scope(scope):
            return fn(*args)
    return run


def _update_gradient(m, d, ctx, arrow: ArrowLayout, rows: RowBlocks, schur_solve: str = "cholesky"):
    """MJX's `_update_gradient` for Newton, with the arrow solve for M / grad."""
    grad = ctx.Ma - d.qfrc_smooth - ctx.qfrc_constraint
    return ctx.replace(grad=grad, Mgrad=arrow_hessian_solve(m, d, ctx.active, grad, arrow, rows, schur_solve))


def _masked_loop(cond, body, value, max_iter: int):
    """`while cond(value) and i < max_iter: value = body(value)` as `max_iter` straight-line copies
    of `body`, each kept only where the loop would still run. Under `vmap` a while loop (or MJX's
    scan of `lax.cond`) already runs the body for every member and selects, so the values are the
    same; what changes is that XLA sees one loop-free program (no loop control or carry copies
    between iterations, fusion across them), at the price of always running `max_iter` bodies."""
    go = cond(value)
    for _ in range(max_iter):
        nxt = body(value)
        value = jax.tree.map(lambda new, old: jnp.where(go, new, old), nxt, value)
        go = go & cond(nxt)
    return value


@contextlib.contextmanager
def _unrolled_linesearch():
    """MJX 3.17.0's `_linesearch` with its zoom loop (`_while_loop_scan`) as `_masked_loop`, while
    a solve is traced. The line search is MJX's private function, reused unchanged but for this
    loop; the module global is restored on exit."""
    saved = mjx_solver._while_loop_scan
    mjx_solver._while_loop_scan = _masked_loop
    try:
        yield
    finally:
        mjx_solver._while_loop_scan = saved


def solve(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout, rows: RowBlocks,
          loop: str = "while", line_search: str = "zoom", schur_solve: str = "cholesky") -> mjx.Data:
    """`mjx._src.solver.solve` for Newton with pyramidal cones, the search direction from
    `arrow_hessian_solve` (MJX 3.17.0's loop, warm start and stopping rule, unchanged; the
    chosen warm start's context is kept, not created again), the constraint Jacobian the
    `rows` of `arrow.constraint_rows` (d's own efc_J is not read).
    `loop` (SimConfig.solver_loop): "while" keeps MJX's loops; "unrolled_linesearch" traces each
    line search's zoom steps, "unrolled" also the Newton iterations, as straight-line masked
    copies (`_masked_loop`): the same iterates, a loop-free program. `line_search`
    (SimConfig.line_search): "zoom" is MJX's, "exact" `linesearch.exact_linesearch` (loop-free
    whatever `loop` says), "exact_fused" the same search in one kernel. `schur_solve`
    (SimConfig.schur_solve): "cholesky" or "fused" (`arrow_hessian_solve`)."""
    if loop not in SOLVER_LOOPS:
        raise ValueError(f"loop must be one of {SOLVER_LOOPS}, got {loop!r}")
    if line_search not in LINE_SEARCHES:
        raise ValueError(f"line_search must be one of {LINE_SEARCHES}, got {line_search!r}")
    if schur_solve not in SCHUR_SOLVES:
        raise ValueError(f"schur_solve must be one of {SCHUR_SOLVES}, got {schur_solve!r}")
    linesearch = _scoped(_LINE_SEARCH, {
        "zoom": mjx_solver._linesearch, "exact": exact_linesearch,
        "exact_fused": functools.partial(exact_linesearch, fused=True)}[line_search])
    update_constraint = _scoped(_CONSTRAINT_UPDATE, mjx_solver._update_constraint)
    update_gradient = _scoped(_DIRECTION, lambda m, d, ctx, arrow, rows: _update_gradient(
        m, d, ctx, arrow, rows, schur_solve))
    Context = mjx_solver.Context
    d_full = d
    jac = ArrowJacobian(rows, arrow, groups=row_groups(d, rows.value.shape[0]))
    d = d.replace(_impl=d._impl.replace(efc_J=jac))

    def cond(ctx):
        improvement = mjx_solver._rescale(m, d, ctx.prev_cost - ctx.cost)
        gradient = mjx_solver._rescale(m, d, jnp.linalg.norm(ctx.grad))
        done = ctx.solver_niter >= m.opt.iterations
        done |= improvement < m.opt.tolerance
        done |= gradient < m.opt.tolerance
        return ~done

    def body(ctx):
        ctx = linesearch(m, d, ctx)
        ctx = update_constraint(m, d, ctx)
        ctx = update_gradient(m, d, ctx, arrow, rows)
        return ctx.replace(search=-ctx.Mgrad, solver_niter=ctx.solver_niter + 1)

    # MJX's warm start: the warm or the smooth qacc, whichever costs less. MJX then creates the
    # chosen qacc's context a third time; it is the same function of the same inputs as the one
    # it chose, so the chosen one is kept (exact, one evaluation of the rows' costs less).
    ctx = Context.create(m, d.replace(qacc=d.qacc_smooth), grad=False)
    if not m.opt.disableflags & DisableBit.WARMSTART:
        warm = Context.create(m, d.replace(qacc=d.qacc_warmstart), grad=False)
        use_warm = warm.cost < ctx.cost
        ctx = jax.tree.map(lambda w, s: jnp.where(use_warm, w, s), warm, ctx)
    ctx = update_gradient(m, d, ctx, arrow, rows)  # d.qacc is read by Context.create alone
    ctx = ctx.replace(search=-ctx.Mgrad)
    with _unrolled_linesearch() if loop != "while" else contextlib.nullcontext():
        if m.opt.iterations == 1:
            ctx = body(ctx)
        elif loop == "unrolled":
            ctx = _masked_loop(cond, body, ctx, m.opt.iterations)
        else:
            ctx = jax.lax.while_loop(cond, body, ctx)
    # solver_niter (MJX's own solve leaves it 0) as Data holds it: the loop's count is a weakly
    # typed int, and a state whose types change between calls recompiles a jitted chunk
    niter = jax.lax.convert_element_type(ctx.solver_niter, d_full._impl.solver_niter.dtype)
    return d_full.tree_replace({"qfrc_constraint": ctx.qfrc_constraint, "qacc": ctx.qacc,
                                "_impl.efc_force": ctx.efc_force, "_impl.solver_niter": niter})


def euler(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout) -> mjx.Data:
    """`mjx.euler` (semi-implicit in velocity, damping implicit) with (M + dt diag(damping)) solved
    in the arrow split (`arrow.solve_mass`), where MJX re-factorises all nv dofs through the
    kinematic tree (factor_m and solve_m, a sequential scan over tree depth)."""
    if m.opt.disableflags & DisableBit.EULERDAMP:
        return mjx.euler(m, d)
    qacc = solve_mass(m, d, arrow, d.qfrc_smooth + d.qfrc_constraint, m.opt.timestep * m.dof_damping)
    return mjx_forward._advance(m, d, d.act_dot, qacc)


def forward(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout, loop: str = "while",
            line_search: str = "zoom", schur_solve: str = "cholesky") -> mjx.Data:
    """`mjx.forward` with the constraint rows in the arrow split and the arrow Newton solve:
    positions, contacts, smooth forces, constraint forces and accelerations, no integration.
    The dense efc_J and MJX's factorisation of M (qLD) are not formed: Data's are left as they
    came in."""
    d, rows = smooth_dynamics(m, d, arrow)
    d = solve(m, d, arrow, rows, loop, line_search, schur_solve)
    return mjx.sensor_acc(m, d)


def step(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout, loop: str = "while",
         line_search: str = "zoom", schur_solve: str = "cholesky") -> mjx.Data:
    """`mjx.step` (forward dynamics, then semi-implicit Euler) in the arrow split: `forward`,
    then the arrow Euler update."""
    if m.opt.integrator != mujoco.mjtIntegrator.mjINT_EULER:
        raise ValueError("newton.step integrates with Euler only")
    return euler(m, forward(m, d, arrow, loop, line_search, schur_solve), arrow)
