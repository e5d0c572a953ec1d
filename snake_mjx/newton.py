"""MJX's Newton constraint solver with the soft floor's arrow-shaped Hessian solved by its Schur
complement instead of a dense Cholesky factorisation of all nv dofs.

Why: on the soft floor nv = 574 (the robot's 34 dofs, servo references included, plus one slide
dof per block slot), and MJX's Newton step forms H = M + J^T D J (nv x nv) and factorises it every
iteration; that is 93% of a CPU step (docs/benchmarks.md, the profile). But H has a fixed sparsity
that MJX cannot see: a block's slide dof hangs from the world, so M has no block-robot and no
block-block entries, and every constraint row (a link-block contact, a ground contact, a servo or
joint row) touches at most one block dof, so J^T D J has no block-block entries either. H is then

    H = [[A, B], [B^T, diag(c)]]   (robot dofs first, A: nr x nr, c: nb block diagonal)

and H x = g is solved exactly through the nr x nr Schur complement S = A - B diag(1/c) B^T:
x_r = S^-1 (g_r - B (g_b / c)), x_b = (g_b - B^T x_r) / c. The solver's iterates are the same
Newton iterates as MJX's (same line search, same constraint update, same stopping rule): only the
linear algebra of the search direction changes, so results differ from `mjx.step` by float
round-off alone (tests/test_newton.py checks the direction against MJX's dense solve and a step
against `mjx.step`).

This reaches into MJX's private solver module (`mujoco.mjx._src.solver`: `Context`,
`_linesearch`, `_update_constraint`), which is why mujoco and mujoco-mjx are pinned (3.17.0);
`step` mirrors `mjx.forward` + `mjx.euler` of that version, its smooth part from
`snake_mjx.smooth`.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx
from mujoco.mjx._src import solver as mjx_solver
from mujoco.mjx._src import support
from mujoco.mjx._src.types import DisableBit

from snake_mjx.smooth import smooth_dynamics


class ArrowLayout(NamedTuple):
    """Static index arrays (numpy) that split the dofs into robot (dense) and block (diagonal)."""

    robot_dof: np.ndarray  # (nr,) dofs of the dense part
    block_dof: np.ndarray  # (nb,) dofs whose rows and columns of M are diagonal
    rr_row: np.ndarray  # lower-triangle entries of M inside the robot part: row, col in [0, nr)
    rr_col: np.ndarray
    rr_adr: np.ndarray  # their addresses in MJX's sparse M (or flat index in the dense M)
    block_diag_adr: np.ndarray  # (nb,) address of each block dof's diagonal entry of M


def arrow_layout(mj_model: mujoco.MjModel, block_dof: np.ndarray) -> ArrowLayout:
    """Check that `block_dof` give an arrow-shaped Hessian and return the index arrays.

    Raises ValueError where the structure does not hold: a block dof that couples to another dof
    through M (its body is not a world child with this one dof), or a constraint row that could
    touch two block dofs (a contact pair of two block geoms, a block geom in automatic collision,
    a tendon through a block joint, any equality constraint), or elliptic cones (MJX's elliptic
    Hessian adds per-contact cone blocks that this solve does not form).
    """
    block_dof = np.unique(np.asarray(block_dof, np.int64).ravel())
    nv = mj_model.nv
    if block_dof.size and (block_dof.min() < 0 or block_dof.max() >= nv):
        raise ValueError(f"block dofs must lie in [0, {nv}), got {block_dof.min()}..{block_dof.max()}")
    if mj_model.opt.cone != mujoco.mjtCone.mjCONE_PYRAMIDAL:
        raise ValueError("the arrow Newton solver supports pyramidal cones only")
    if mj_model.neq:
        raise ValueError("the arrow Newton solver does not handle equality constraints")
    is_block = np.zeros(nv, bool)
    is_block[block_dof] = True
    robot_dof = np.flatnonzero(~is_block)
    pos = np.full(nv, -1)
    pos[robot_dof] = np.arange(robot_dof.size)
    body = mj_model.dof_bodyid[block_dof]  # a block body: child of the world, moved by this one dof
    bad = (mj_model.body_parentid[body] != 0) | (mj_model.body_dofnum[body] != 1)
    if np.any(bad):
        dof = block_dof[np.argmax(bad)]
        raise ValueError(f"dof {dof} (body {mj_model.dof_bodyid[dof]}) is not the single dof of a "
                         "world child")
    block_body = np.zeros(mj_model.nbody, bool)
    block_body[body] = True
    on_block = block_body[mj_model.geom_bodyid]  # (ngeom,)
    if np.any(on_block[mj_model.pair_geom1] & on_block[mj_model.pair_geom2]):
        raise ValueError("a contact pair joins two block geoms: its rows touch two block dofs")
    if np.any(on_block & ((mj_model.geom_contype | mj_model.geom_conaffinity) != 0)):
        raise ValueError("block geoms must collide through explicit <pair>s only (contype = "
                         "conaffinity = 0), so that no automatic contact joins two blocks")
    block_joint = np.zeros(mj_model.njnt, bool)
    block_joint[mj_model.dof_jntid[block_dof]] = True
    joint_wraps = mj_model.wrap_type == mujoco.mjtWrap.mjWRAP_JOINT
    if np.any(block_joint[mj_model.wrap_objid[joint_wraps]]):
        raise ValueError("a tendon runs through a block joint")
    # Lower-triangle (i, j) entries of M in MuJoCo's sparse pattern, row by row (as MJX's
    # support.full_m reads them), addressed as MJX stores M: in that order when it is sparse
    # (nv >= 60), row-major otherwise.
    rows = np.repeat(np.arange(nv), mj_model.M_rownnz)
    cols = np.asarray(mj_model.M_colind, np.int64)
    adrs = np.arange(rows.size) if support.is_sparse(mj_model) else rows * nv + cols
    off_diag = rows != cols
    if np.any(off_diag & (is_block[rows] | is_block[cols])):
        raise ValueError("a block dof couples to another dof through the mass matrix")
    robot = ~is_block[rows]
    diag_adr = np.zeros(nv, np.int64)
    diag_adr[rows[~off_diag]] = adrs[~off_diag]
    return ArrowLayout(
        robot_dof=robot_dof,
        block_dof=block_dof,
        rr_row=pos[rows[robot]],
        rr_col=pos[cols[robot]],
        rr_adr=adrs[robot],
        block_diag_adr=diag_adr[block_dof],
    )


def _mass_parts(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout):
    """(robot part of M as a dense nr x nr matrix, diagonal of M at the block dofs)."""
    M = d._impl.M if support.is_sparse(m) else d._impl.M.reshape(-1)
    nr = arrow.robot_dof.size
    lower = jnp.zeros((nr, nr), M.dtype).at[arrow.rr_row, arrow.rr_col].set(M[arrow.rr_adr])
    m_rr = lower + jnp.tril(lower, -1).T
    return m_rr, M[arrow.block_diag_adr]


class RowBlocks(NamedTuple):
    """The constraint Jacobian split along the arrow, once per step (efc_J is fixed during the
    solve): its robot columns, and for each row the one block dof it touches and its entry there
    (block 0 with entry 0 for a row that touches none; `arrow_layout` rules out two)."""

    jac_robot: jax.Array  # (nefc, nr)
    block: jax.Array  # (nefc,) int: index into arrow.block_dof
    value: jax.Array  # (nefc,)


def row_blocks(d: mjx.Data, arrow: ArrowLayout) -> RowBlocks:
    jac = d._impl.efc_J
    jac_b = jac[:, arrow.block_dof]
    block = jnp.argmax(jac_b != 0, axis=1)
    return RowBlocks(jac[:, arrow.robot_dof], block, jnp.take_along_axis(jac_b, block[:, None], 1)[:, 0])


class ArrowJacobian(NamedTuple):
    """efc_J as an operator on the arrow split: `J @ v` and `J.T @ f` from the robot columns and
    each row's one block entry (`RowBlocks`), O(nefc * (nr + 1)) instead of O(nefc * nv) (1052 x
    574 per member at cap 256, read from memory twice per Newton iteration).

    It stands in for `efc_J` in the `Data` that MJX's solver functions see during the solve
    (`Context.create`, `_linesearch` and `_update_constraint` only form `efc_J @ v` and
    `efc_J.T @ f`), so those functions run unchanged; the products differ from the dense ones by
    summation order alone."""

    rows: RowBlocks
    arrow: ArrowLayout
    nv: int
    transposed: bool = False

    @property
    def T(self) -> "ArrowJacobian":  # noqa: N802 (numpy's name)
        return self._replace(transposed=not self.transposed)

    def __matmul__(self, x: jax.Array) -> jax.Array:
        r, b, rows = self.arrow.robot_dof, self.arrow.block_dof, self.rows
        if self.transposed:  # (nv,) = J^T f
            on_block = jax.ops.segment_sum(rows.value * x, rows.block, b.size)
            return jnp.zeros(self.nv, x.dtype).at[r].set(rows.jac_robot.T @ x).at[b].set(on_block)
        return rows.jac_robot @ x[r] + rows.value * x[b][rows.block]  # (nefc,) = J v


def arrow_hessian_solve(m: mjx.Model, d: mjx.Data, active: jax.Array, grad: jax.Array,
                        arrow: ArrowLayout, rows: RowBlocks | None = None) -> jax.Array:
    """H^-1 grad for H = M + J^T diag(D * active) J, through the Schur complement (module doc).
    The block columns of J enter as one entry per row (`RowBlocks`): B and diag(c) are segment
    sums over the rows, O(nefc * nr), not the (nr x nefc) @ (nefc x nb) product of the dense
    block columns (19 M multiply-adds a call at cap 256)."""
    r, b = arrow.robot_dof, arrow.block_dof
    rows = row_blocks(d, arrow) if rows is None else rows
    weight = d._impl.efc_D * active
    weighted_r = weight[:, None] * rows.jac_robot
    m_rr, m_bb = _mass_parts(m, d, arrow)
    a = m_rr + rows.jac_robot.T @ weighted_r  # (nr, nr)
    coupling = jax.ops.segment_sum(weighted_r * rows.value[:, None], rows.block, b.size).T  # (nr, nb): B
    c = m_bb + jax.ops.segment_sum(weight * rows.value**2, rows.block, b.size)  # (nb,) the block diagonal
    coupling_over_c = coupling / c
    schur = a - coupling_over_c @ coupling.T
    schur = 0.5 * (schur + schur.T)  # as MJX: symmetrise before Cholesky
    g_r, g_b = grad[r], grad[b]
    factor = jax.scipy.linalg.cho_factor(schur)
    x_r = jax.scipy.linalg.cho_solve(factor, g_r - coupling_over_c @ g_b)
    x_b = (g_b - coupling.T @ x_r) / c
    return jnp.zeros_like(grad).at[r].set(x_r).at[b].set(x_b)


def _update_gradient(m, d, ctx, arrow: ArrowLayout, rows: RowBlocks):
    """MJX's `_update_gradient` for Newton, with the arrow solve for M / grad."""
    grad = ctx.Ma - d.qfrc_smooth - ctx.qfrc_constraint
    return ctx.replace(grad=grad, Mgrad=arrow_hessian_solve(m, d, ctx.active, grad, arrow, rows))


def solve(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout) -> mjx.Data:
    """`mjx._src.solver.solve` for Newton with pyramidal cones, the search direction from
    `arrow_hessian_solve` (MJX 3.17.0's loop, warm start and stopping rule, unchanged)."""
    Context = mjx_solver.Context
    rows = row_blocks(d, arrow)
    d_full = d
    d = d.replace(_impl=d._impl.replace(efc_J=ArrowJacobian(rows, arrow, m.nv)))

    def cond(ctx):
        improvement = mjx_solver._rescale(m, d, ctx.prev_cost - ctx.cost)
        gradient = mjx_solver._rescale(m, d, jnp.linalg.norm(ctx.grad))
        done = ctx.solver_niter >= m.opt.iterations
        done |= improvement < m.opt.tolerance
        done |= gradient < m.opt.tolerance
        return ~done

    def body(ctx):
        ctx = mjx_solver._linesearch(m, d, ctx)
        ctx = mjx_solver._update_constraint(m, d, ctx)
        ctx = _update_gradient(m, d, ctx, arrow, rows)
        return ctx.replace(search=-ctx.Mgrad, solver_niter=ctx.solver_niter + 1)

    qacc = d.qacc_smooth
    if not m.opt.disableflags & DisableBit.WARMSTART:
        warm = Context.create(m, d.replace(qacc=d.qacc_warmstart), grad=False)
        smth = Context.create(m, d.replace(qacc=d.qacc_smooth), grad=False)
        qacc = jnp.where(warm.cost < smth.cost, d.qacc_warmstart, d.qacc_smooth)
    d = d.replace(qacc=qacc)
    ctx = _update_gradient(m, d, Context.create(m, d, grad=False), arrow, rows)
    ctx = ctx.replace(search=-ctx.Mgrad)
    if m.opt.iterations == 1:
        ctx = body(ctx)
    else:
        ctx = jax.lax.while_loop(cond, body, ctx)
    return d_full.tree_replace({"qfrc_constraint": ctx.qfrc_constraint, "qacc": ctx.qacc,
                                "_impl.efc_force": ctx.efc_force})


def step(m: mjx.Model, d: mjx.Data, arrow: ArrowLayout) -> mjx.Data:
    """`mjx.step` (forward dynamics, then semi-implicit Euler) with the arrow Newton solve."""
    if m.opt.integrator != mujoco.mjtIntegrator.mjINT_EULER:
        raise ValueError("newton.step integrates with Euler only")
    d = smooth_dynamics(m, d)
    if d._impl.efc_J.size == 0:
        d = d.replace(qacc=d.qacc_smooth)
    else:
        d = solve(m, d, arrow)
        d = mjx.sensor_acc(m, d)
    return mjx.euler(m, d)
